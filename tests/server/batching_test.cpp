// Batching: sessions due together share one generator step, max_batch splits a step, and no
// step holds two frames of one session. The scheduler runs the real shipped network through a
// generator that records which states each step held; the Generate tests and separate concurrent
// Stream calls read the same from the server's batch-size histogram over HTTP.
#include <gtest/gtest.h>

#include <condition_variable>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "server/engine/scheduler.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

using server::GeneratedFrame;
using server::Scheduler;
using server::Session;
using server::SessionOptions;

// The real generator, recording the states of every step.
class CountingGenerator : public Generator {
 public:
  explicit CountingGenerator(std::unique_ptr<Generator> inner) : inner_(std::move(inner)) {}
  const ModelInfo& info() const override { return inner_->info(); }
  SessionState start(const Seed& seed, uint64_t rng_seed, float noise_scale, StyleMode style,
                     OutputFormat format) const override {
    return inner_->start(seed, rng_seed, noise_scale, style, format);
  }
  void step(const std::vector<SessionState*>& states,
            std::vector<std::vector<float>>& out) const override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      steps_.emplace_back(states.begin(), states.end());
      threads_.push_back(std::this_thread::get_id());
    }
    inner_->step(states, out);
  }
  std::vector<std::thread::id> threads() const {  // of each step
    std::lock_guard<std::mutex> lock(mu_);
    return threads_;
  }
  std::vector<float> output(const SessionState& state) const override { return inner_->output(state); }
  std::vector<std::vector<const SessionState*>> steps() const {
    std::lock_guard<std::mutex> lock(mu_);
    return steps_;
  }

 private:
  std::unique_ptr<Generator> inner_;
  mutable std::mutex mu_;
  mutable std::vector<std::vector<const SessionState*>> steps_;
  mutable std::vector<std::thread::id> threads_;
};

// Collects one session's frames; the test waits on them.
class Sink : public server::FrameSink {
 public:
  void on_frame(const GeneratedFrame& frame) override {
    std::lock_guard<std::mutex> lock(mu_);
    indices_.push_back(frame.index);
    dues_.push_back(frame.due);
    cv_.notify_all();
  }
  void on_end(bool error, const std::string& message) override {
    std::lock_guard<std::mutex> lock(mu_);
    ended_ = true;
    error_ = error ? message : "";
    cv_.notify_all();
  }
  bool wait_frames(size_t n) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(60), [&] { return indices_.size() >= n; });
  }
  bool wait_end() {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(60), [&] { return ended_; });
  }
  std::vector<int64_t> indices() {
    std::lock_guard<std::mutex> lock(mu_);
    return indices_;
  }
  std::string error() {
    std::lock_guard<std::mutex> lock(mu_);
    return error_;
  }
  std::vector<server::Clock::time_point> dues() {
    std::lock_guard<std::mutex> lock(mu_);
    return dues_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<int64_t> indices_;  // of the frames received
  std::vector<server::Clock::time_point> dues_;
  bool ended_ = false;
  std::string error_;
};

struct Fixture {
  CountingGenerator* generator = nullptr;
  std::shared_ptr<server::LoadedModel> model;
  std::vector<std::shared_ptr<Sink>> sinks;
  std::vector<std::shared_ptr<Session>> sessions;

  Fixture() {
    model = std::make_shared<server::LoadedModel>();
    model->version = "counting";
    auto g = std::make_unique<CountingGenerator>(load_native_generator(default_model_dir()));
    generator = g.get();
    model->generator = std::move(g);
  }
  // Every session ended without an error after frames 0 .. frames-1, in order.
  void expect_complete(int frames) {
    for (auto& sink : sinks) {
      ASSERT_TRUE(sink->wait_end());
      EXPECT_EQ(sink->error(), "");
      const auto indices = sink->indices();
      ASSERT_EQ(indices.size(), static_cast<size_t>(frames));
      for (int i = 0; i < frames; ++i) EXPECT_EQ(indices[i], i);
    }
  }
  // n sessions that are always due (Generate's), run to their last frame.
  void run_always_due(Scheduler& scheduler, int n, int frames) {
    SessionOptions options;
    options.max_frames = frames;
    options.flow_controlled = false;
    add(scheduler, n, options);
    expect_complete(frames);
  }
  void add(Scheduler& scheduler, int n, SessionOptions options) {
    for (int i = 0; i < n; ++i) {
      sinks.push_back(std::make_shared<Sink>());
      sessions.push_back(std::make_shared<Session>(
          model,
          model->generator->start(Seed{}, 100 + sessions.size(), 1.0f, StyleMode::kCurrent,
                                  OutputFormat::kChannels),
          options, sinks.back()));
      scheduler.add(sessions.back());
    }
  }
};

// No step holds a state twice; returns the largest step.
size_t check_steps(const std::vector<std::vector<const SessionState*>>& steps) {
  size_t largest = 0;
  for (size_t k = 0; k < steps.size(); ++k) {
    const std::set<const SessionState*> distinct(steps[k].begin(), steps[k].end());
    EXPECT_EQ(distinct.size(), steps[k].size()) << "step " << k << " holds a session twice";
    largest = std::max(largest, steps[k].size());
  }
  return largest;
}

// Unpaced, flow-controlled sessions written in the same round are due together: each round is
// one step of all of them. The queue delay (ten minutes) never elapses here: a batch that is not
// full waits for it only while more writes are pending, and the last write of a round wakes the
// loop (writable() wakes it only when that changes its decision).
TEST(Batching, SessionsDueTogetherShareOneStep) {
  Fixture f;
  Scheduler scheduler(/*threads=*/1, /*max_batch=*/256, /*max_queue_delay_ms=*/600000, nullptr);
  constexpr int kSessions = 6, kFrames = 5;
  SessionOptions options;
  options.max_frames = kFrames;
  f.add(scheduler, kSessions, options);
  for (size_t round = 1; round <= kFrames; ++round) {
    for (auto& sink : f.sinks) ASSERT_TRUE(sink->wait_frames(round)) << "round " << round;
    // Frame 0 of each session is its seed pose (no step); each later round is one shared step.
    const auto steps = f.generator->steps();
    ASSERT_EQ(steps.size(), round - 1);
    if (round > 1) {
      EXPECT_EQ(steps.back().size(), static_cast<size_t>(kSessions)) << "round " << round;
    }
    if (round < kFrames)
      for (auto& s : f.sessions) scheduler.writable(s.get());  // every frame written at once
  }
  for (auto& sink : f.sinks) ASSERT_TRUE(sink->wait_end());
  check_steps(f.generator->steps());
  for (auto& sink : f.sinks) {
    const auto indices = sink->indices();
    ASSERT_EQ(indices.size(), static_cast<size_t>(kFrames));
    for (int i = 0; i < kFrames; ++i) EXPECT_EQ(indices[i], i);
  }
}

// Paced sessions of one fps are spread over eight phases of the period in the order they
// arrive (two per phase here), so a step holds a phase's sessions, not all of them; each
// session's frames stay exactly one period apart. Due times are computed, not measured.
TEST(Batching, PacedSessionsAreSpreadOverThePeriodsPhases) {
  Fixture f;
  Scheduler scheduler(/*threads=*/1, /*max_batch=*/256, /*max_queue_delay_ms=*/2, nullptr);
  constexpr int kSessions = 16, kFrames = 3;
  SessionOptions options;
  options.max_frames = kFrames;
  options.fps = 30;
  f.add(scheduler, kSessions, options);
  for (auto& sink : f.sinks) ASSERT_TRUE(sink->wait_end());
  const auto period = std::chrono::duration_cast<server::Clock::duration>(std::chrono::duration<double>(1.0 / 30));
  std::map<server::Clock::rep, int> sessions_at_phase;
  for (int i = 0; i < kSessions; ++i) {
    const auto dues = f.sinks[i]->dues();
    ASSERT_EQ(dues.size(), static_cast<size_t>(kFrames));
    for (int k = 1; k < kFrames; ++k) EXPECT_EQ(dues[k] - dues[k - 1], period) << "session " << i;
    ++sessions_at_phase[(dues[0].time_since_epoch() % period).count()];
  }
  ASSERT_EQ(sessions_at_phase.size(), 8u);
  server::Clock::rep previous = -1;
  for (const auto& [phase, count] : sessions_at_phase) {
    EXPECT_EQ(count, 2) << "phase " << phase;
    if (previous >= 0) {
      EXPECT_NEAR(phase - previous, (period / 8).count(), 1);  // rounding of period * k / 8
    }
    previous = phase;
  }
}

// Sessions that are always due (Generate's) and more of them than max_batch: every step is at
// most max_batch, holds each session once, and every session still gets all its frames.
TEST(Batching, MaxBatchSplitsTheStep) {
  Fixture f;
  constexpr size_t kMaxBatch = 4;
  constexpr int kSessions = 10, kFrames = 6;
  Scheduler scheduler(1, kMaxBatch, 60000, nullptr);
  f.run_always_due(scheduler, kSessions, kFrames);
  const auto steps = f.generator->steps();
  EXPECT_EQ(check_steps(steps), kMaxBatch);
  size_t states = 0;
  for (const auto& step : steps) states += step.size();
  EXPECT_EQ(states, static_cast<size_t>(kSessions * (kFrames - 1)));
}

// Two step loops: the sessions are split between them, each loop's steps hold only its own
// sessions (so one session's frames stay in order on one thread), both loops step the one shared
// model at the same time on buffers of their own, and every session gets all its frames.
TEST(Batching, StepLoopsSplitTheSessionsAndStepTheSharedModelApart) {
  Fixture f;
  Scheduler scheduler(/*threads=*/2, /*max_batch=*/256, 60000, nullptr);
  ASSERT_EQ(scheduler.threads(), 2u);
  // Long enough that every session is still running when the last is added (a loop whose
  // sessions had all ended would be the least loaded again).
  constexpr int kSessions = 8, kFrames = 1000;
  f.run_always_due(scheduler, kSessions, kFrames);
  const auto steps = f.generator->steps();
  const auto threads = f.generator->threads();
  check_steps(steps);
  std::map<std::thread::id, std::set<const SessionState*>> stepped_by;
  for (size_t k = 0; k < steps.size(); ++k) stepped_by[threads[k]].insert(steps[k].begin(), steps[k].end());
  ASSERT_EQ(stepped_by.size(), 2u) << "steps ran on " << stepped_by.size() << " threads";
  const auto& a = stepped_by.begin()->second;
  const auto& b = std::next(stepped_by.begin())->second;
  for (const SessionState* s : a) EXPECT_EQ(b.count(s), 0u) << "a session stepped on both loops";
  EXPECT_EQ(a.size(), kSessions / 2u);
  EXPECT_EQ(b.size(), kSessions / 2u);
}

// Through the server: the sequences of one Generate are stepped together, as the batch-size
// histogram shows; with max_batch below the count, no step is larger than max_batch.
double generate_and_scrape(TestServer& t, int count, int frames, std::string& metrics) {
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  v1::GenerateRequest req;
  req.set_count(count);
  req.set_frames(frames);
  auto reader = stub->Generate(&ctx, req);
  v1::GenerateResponse msg;
  int sequences = 0;
  while (reader->Read(&msg)) sequences += msg.has_sequence();
  EXPECT_TRUE(reader->Finish().ok());
  EXPECT_EQ(sequences, count);
  metrics = http_get(t.metrics_port(), "/metrics");
  return sample(metrics, "motion_batch_size_count");
}

TEST(Batching, GenerateSequencesShareSteps) {
  TestServer t;
  constexpr int kCount = 8, kFrames = 30;
  std::string metrics;
  const double steps = generate_and_scrape(t, kCount, kFrames, metrics);
  // Frame 0 is each sequence's seed pose; every later frame of all of them is one shared step
  // (stepped alone they would take kCount * (kFrames - 1) steps).
  EXPECT_EQ(steps, kFrames - 1);
  EXPECT_EQ(sample(metrics, "motion_batch_size_sum"), kCount * (kFrames - 1));
  EXPECT_EQ(sample(metrics, "motion_batch_size_bucket{le=\"4\"}"), 0);
}

TEST(Batching, GenerateStepsAreSplitAtMaxBatch) {
  TestServer t([](server::ServerConfig& c) { c.max_batch = 4; });
  constexpr int kCount = 10, kFrames = 12;
  std::string metrics;
  const double steps = generate_and_scrape(t, kCount, kFrames, metrics);
  EXPECT_EQ(sample(metrics, "motion_batch_size_sum"), kCount * (kFrames - 1));
  EXPECT_EQ(sample(metrics, "motion_batch_size_bucket{le=\"4\"}"), steps);  // none above 4
  EXPECT_GE(steps, (kCount * (kFrames - 1) + 3) / 4);
}

// Separate Stream calls, each on a channel of its own, share forward steps while they run at
// once: an unpaced session falls due when its previous frame is written, and the step loop waits
// up to max_queue_delay_ms for the writes it still awaits (server/engine/scheduler.cpp;
// docs/PERFORMANCE.md: 100 unpaced sessions shared ~61-sample steps). Read from the server's own
// motion_batch_size over HTTP while all of them run; each session's frames are still those of
// the generator run alone.
TEST(Batching, ConcurrentStreamCallsShareSteps) {
  TestServer t;  // one step loop: every session batches with every other
  constexpr int kSessions = 8, kCompared = 60, kWindow = 300;
  std::vector<std::unique_ptr<LiveStream>> streams;
  for (int i = 0; i < kSessions; ++i) {
    v1::OpenSession open;
    open.set_rng_seed(700 + i);  // no max_frames: they run until stopped, so all overlap
    streams.push_back(std::make_unique<LiveStream>(t.channel(), open));
  }
  for (auto& s : streams) ASSERT_TRUE(s->wait_frames(kCompared));
  // The period: from once every session runs to once each has kWindow frames more.
  const HistogramTotals before = scrape_histogram(t.metrics_port(), "motion_batch_size");
  size_t most = 0;
  for (auto& s : streams) most = std::max(most, s->frames());
  for (auto& s : streams) ASSERT_TRUE(s->wait_frames(most + kWindow));
  const HistogramTotals after = scrape_histogram(t.metrics_port(), "motion_batch_size");
  const double mean = mean_between(before, after);
  RecordProperty("mean_batch_size", std::to_string(mean));
  EXPECT_GE(mean, kSessions / 2.0) << (after.sum - before.sum) << " frames in "
                                   << (after.count - before.count) << " steps";

  v1::StreamRequest stop;
  stop.mutable_stop();
  auto direct = load_native_generator(default_model_dir());
  for (int i = 0; i < kSessions; ++i) {
    streams[i]->send(stop);
    v1::SessionEnd end;
    ASSERT_TRUE(streams[i]->finish(&end).ok());
    EXPECT_EQ(end.reason(), v1::END_REASON_STOPPED);
    const auto frames = streams[i]->copy();
    const auto expected = direct_frames(*direct, Seed{}, 700 + i, 1, from_proto(streams[i]->header().style()),
                                        OutputFormat::kChannels, kCompared);
    for (int f = 0; f < kCompared; ++f) {
      ASSERT_EQ(frames[f].index(), f) << "session " << i;
      ASSERT_LT(max_abs_diff(frames[f], expected[f]), kChannelTolerance) << "session " << i << " frame " << f;
    }
  }
}

}  // namespace
}  // namespace motion::test
