// StreamGroup: many sessions on one stream. Each session's frames equal its Stream twin's (the
// generator run alone), a step's frames share a message, Streams beside a group share its
// steps, a refused command ends only itself, each session counts against the cap, a reader that
// stops holds a frame per session at most, and disconnect, idleness and shutdown end every
// session.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <thread>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

// One key's events as the client saw them.
struct KeyEvents {
  std::vector<v1::SessionHeader> headers;
  std::vector<v1::Frame> frames;
  std::vector<v1::SessionEnd> ends;
  std::vector<v1::CommandError> errors;
};

// A StreamGroup call whose events a background thread collects by key.
class LiveGroup {
 public:
  explicit LiveGroup(const std::shared_ptr<grpc::Channel>& channel)
      : stub_(v1::MotionSynthesis::NewStub(channel)), stream_(stub_->StreamGroup(&ctx_)) {
    reader_ = std::thread([this] {
      v1::GroupResponse msg;
      while (stream_->Read(&msg)) {
        std::lock_guard<std::mutex> lock(mu_);
        int frames = 0;
        for (const v1::GroupEvent& e : msg.events()) {
          KeyEvents& k = keys_[e.key()];
          if (e.has_header()) k.headers.push_back(e.header());
          if (e.has_frame()) {
            k.frames.push_back(e.frame());
            ++frames;
          }
          if (e.has_end()) k.ends.push_back(e.end());
          if (e.has_error()) k.errors.push_back(e.error());
        }
        if (frames > 0) frame_messages_.push_back(frames);
        cv_.notify_all();
      }
    });
  }
  ~LiveGroup() {
    if (reader_.joinable()) {
      ctx_.TryCancel();
      reader_.join();
    }
  }
  void send(const std::vector<std::pair<uint32_t, v1::StreamRequest>>& commands) {
    v1::GroupRequest r;
    for (const auto& [key, command] : commands) {
      auto* c = r.add_commands();
      c->set_key(key);
      *c->mutable_command() = command;
    }
    ASSERT_TRUE(stream_->Write(r));
  }
  // Hang guard of 60 s: waits on what the server sends.
  bool wait(const std::function<bool(const std::map<uint32_t, KeyEvents>&)>& done) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(60), [&] { return done(keys_); });
  }
  KeyEvents key(uint32_t k) {
    std::lock_guard<std::mutex> lock(mu_);
    return keys_[k];
  }
  std::vector<int> frame_messages() {
    std::lock_guard<std::mutex> lock(mu_);
    return frame_messages_;
  }
  grpc::Status finish() {
    stream_->WritesDone();
    reader_.join();
    return stream_->Finish();
  }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<v1::MotionSynthesis::Stub> stub_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GroupRequest, v1::GroupResponse>> stream_;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<uint32_t, KeyEvents> keys_;
  std::vector<int> frame_messages_;  // frames per message that carried any
};

v1::StreamRequest open_command(uint64_t rng_seed, int64_t max_frames, double fps = 0) {
  v1::OpenSession open;
  open.set_rng_seed(rng_seed);
  open.set_max_frames(max_frames);
  open.set_fps(fps);
  return open_request(open);
}

v1::StreamRequest stop_command() {
  v1::StreamRequest r;
  r.mutable_stop();
  return r;
}

bool ended(const KeyEvents& k) { return !k.ends.empty(); }

int ended_count(const std::map<uint32_t, KeyEvents>& keys) {
  int n = 0;
  for (const auto& [key, k] : keys) n += ended(k) ? 1 : 0;
  return n;
}

TEST(StreamGroup, SessionsMatchTheGeneratorRunAloneAndShareMessages) {
  TestServer t([](server::ServerConfig& c) { c.inference_threads = 2; });
  constexpr int kSessions = 8, kFrames = 12;
  LiveGroup group(t.channel());
  std::vector<std::pair<uint32_t, v1::StreamRequest>> opens;
  for (uint32_t k = 0; k < kSessions; ++k) opens.emplace_back(100 + k, open_command(500 + k, kFrames));
  group.send(opens);
  ASSERT_TRUE(group.wait([](const auto& keys) { return ended_count(keys) == kSessions; }));
  EXPECT_TRUE(group.finish().ok());

  auto direct = load_native_generator(default_model_dir());
  std::set<std::string> ids;
  int frames = 0;
  for (uint32_t k = 0; k < kSessions; ++k) {
    const KeyEvents e = group.key(100 + k);
    ASSERT_EQ(e.headers.size(), 1u) << "key " << 100 + k;
    EXPECT_EQ(e.headers[0].rng_seed(), 500 + k);
    ids.insert(e.headers[0].session_id());
    ASSERT_EQ(e.frames.size(), static_cast<size_t>(kFrames)) << "key " << 100 + k;
    const auto expected = direct_frames(*direct, Seed{}, 500 + k, 1, from_proto(e.headers[0].style()),
                                        OutputFormat::kChannels, kFrames);
    for (int f = 0; f < kFrames; ++f) {
      ASSERT_EQ(e.frames[f].index(), f);
      EXPECT_TRUE(e.frames[f].has_sent_time());
      EXPECT_LT(max_abs_diff(e.frames[f], expected[f]), kChannelTolerance) << "key " << 100 + k;
    }
    ASSERT_EQ(e.ends.size(), 1u);
    EXPECT_EQ(e.ends[0].reason(), v1::END_REASON_MAX_FRAMES);
    EXPECT_EQ(e.ends[0].frames(), kFrames);
    EXPECT_TRUE(e.errors.empty());
    frames += kFrames;
  }
  EXPECT_EQ(ids.size(), static_cast<size_t>(kSessions));
  // Once the opens have settled, a loop's step is one message: far fewer messages than frames.
  const std::vector<int> messages = group.frame_messages();
  EXPECT_LE(messages.size(), static_cast<size_t>(frames / 2)) << frames << " frames";
  EXPECT_GE(*std::max_element(messages.begin(), messages.end()), kSessions / 2);
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  EXPECT_TRUE(eventually([&] { return t.server().scheduler().size() == 0; }));
}

// A Stream beside a StreamGroup shares its steps: on one step loop the unpaced sessions of both
// fall due as their writes complete and are stepped together (server/engine/scheduler.cpp), so
// steps hold more sessions than either side has (kGroup = kStreams = 4), read from the server's
// motion_batch_size over HTTP while all run. Each session's frames are still the generator's alone.
TEST(StreamGroup, SessionsShareStepsWithStreamsBesideIt) {
  TestServer t;  // one step loop
  constexpr uint32_t kGroup = 4;
  constexpr int kStreams = 4, kCompared = 60, kWindow = 300;
  LiveGroup group(t.channel());
  std::vector<std::pair<uint32_t, v1::StreamRequest>> opens;
  for (uint32_t k = 0; k < kGroup; ++k) opens.emplace_back(k, open_command(800 + k, 0));  // until stopped
  group.send(opens);
  std::vector<std::unique_ptr<LiveStream>> streams;
  for (int i = 0; i < kStreams; ++i) {
    v1::OpenSession open;
    open.set_rng_seed(900 + i);
    streams.push_back(std::make_unique<LiveStream>(t.channel(), open));
  }
  const auto group_has = [&](size_t n) {
    return group.wait([&](const auto& keys) {
      if (keys.size() < kGroup) return false;
      for (const auto& [key, k] : keys)
        if (k.frames.size() < n) return false;
      return true;
    });
  };
  ASSERT_TRUE(group_has(kCompared));
  for (auto& s : streams) ASSERT_TRUE(s->wait_frames(kCompared));
  // The period: from once every session runs to once each has kWindow frames more.
  const HistogramTotals before = scrape_histogram(t.metrics_port(), "motion_batch_size");
  size_t most = 0;
  for (auto& s : streams) most = std::max(most, s->frames());
  for (uint32_t k = 0; k < kGroup; ++k) most = std::max(most, group.key(k).frames.size());
  ASSERT_TRUE(group_has(most + kWindow));
  for (auto& s : streams) ASSERT_TRUE(s->wait_frames(most + kWindow));
  const HistogramTotals after = scrape_histogram(t.metrics_port(), "motion_batch_size");
  const double mean = mean_between(before, after);
  RecordProperty("mean_batch_size", std::to_string(mean));
  // Apart, no step could hold more than 4 (the mean would be at most 4).
  EXPECT_GE(mean, 0.75 * (kGroup + kStreams)) << (after.sum - before.sum) << " frames in "
                                              << (after.count - before.count) << " steps";

  std::vector<std::pair<uint32_t, v1::StreamRequest>> stops;
  for (uint32_t k = 0; k < kGroup; ++k) stops.emplace_back(k, stop_command());
  group.send(stops);
  ASSERT_TRUE(group.wait([](const auto& keys) { return ended_count(keys) == static_cast<int>(kGroup); }));
  EXPECT_TRUE(group.finish().ok());
  auto direct = load_native_generator(default_model_dir());
  const auto expect_alone = [&](const std::vector<v1::Frame>& frames, uint64_t rng_seed, v1::StyleMode style) {
    const auto expected =
        direct_frames(*direct, Seed{}, rng_seed, 1, from_proto(style), OutputFormat::kChannels, kCompared);
    for (int f = 0; f < kCompared; ++f) {
      ASSERT_EQ(frames[f].index(), f) << "rng seed " << rng_seed;
      ASSERT_LT(max_abs_diff(frames[f], expected[f]), kChannelTolerance) << "rng seed " << rng_seed << " frame " << f;
    }
  };
  for (uint32_t k = 0; k < kGroup; ++k) {
    const KeyEvents e = group.key(k);
    EXPECT_EQ(e.ends.at(0).reason(), v1::END_REASON_STOPPED);
    expect_alone(e.frames, 800 + k, e.headers.at(0).style());
  }
  for (int i = 0; i < kStreams; ++i) {
    streams[i]->send(stop_command());
    v1::SessionEnd end;
    ASSERT_TRUE(streams[i]->finish(&end).ok());
    EXPECT_EQ(end.reason(), v1::END_REASON_STOPPED);
    expect_alone(streams[i]->copy(), 900 + i, streams[i]->header().style());
  }
}

// A small paced group shares one loop and phase: each tick's frames arrive as one message.
TEST(StreamGroup, ASmallPacedGroupsTickArrivesInOneMessage) {
  TestServer t([](server::ServerConfig& c) { c.inference_threads = 2; });
  constexpr int kSessions = 8, kFrames = 12;
  LiveGroup group(t.channel());
  std::vector<std::pair<uint32_t, v1::StreamRequest>> opens;
  for (uint32_t k = 0; k < kSessions; ++k) opens.emplace_back(k, open_command(k + 1, kFrames, 30));
  group.send(opens);
  ASSERT_TRUE(group.wait([](const auto& keys) { return ended_count(keys) == kSessions; }));
  EXPECT_TRUE(group.finish().ok());
  const std::vector<int> messages = group.frame_messages();
  // The opens may straddle the first tick; every tick after it is whole.
  EXPECT_GE(std::count(messages.begin(), messages.end(), kSessions), kFrames - 3)
      << ::testing::PrintToString(messages);
}

// 300 opens while the client does not read: their headers (each with the skeleton, ~11 KB) wait
// behind the first write, in messages of about 1 MB, which a client reading at most 1.5 MB per
// message then receives.
TEST(StreamGroup, HeadersWaitingForTheReaderAreSplitIntoMessagesOfAboutOneMegabyte) {
  TestServer t([](server::ServerConfig& c) { c.max_sessions = 300; });
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(3 << 19);
  auto stub = v1::MotionSynthesis::NewStub(
      grpc::CreateCustomChannel(t.address(), grpc::InsecureChannelCredentials(), args));
  grpc::ClientContext ctx;
  auto stream = stub->StreamGroup(&ctx);
  constexpr int kSessions = 300;
  v1::GroupRequest opens;
  for (int k = 0; k < kSessions; ++k) {
    auto* c = opens.add_commands();
    c->set_key(static_cast<uint32_t>(k));
    *c->mutable_command() = open_command(static_cast<uint64_t>(k) + 1, 2, 0.5);  // 2 s apart
  }
  ASSERT_TRUE(stream->Write(opens));
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == kSessions; }));
  std::map<uint32_t, int64_t> frames;  // received, plus those the end says were dropped
  int ends = 0, messages = 0;
  for (v1::GroupResponse msg; ends < kSessions && stream->Read(&msg); ++messages)
    for (const v1::GroupEvent& e : msg.events()) {
      frames[e.key()] += e.has_frame() ? 1 : e.has_end() ? e.end().dropped_frames() : 0;
      ends += e.has_end() ? 1 : 0;
      EXPECT_FALSE(e.has_error()) << e.error().message();
    }
  ASSERT_EQ(ends, kSessions);
  stream->WritesDone();
  const grpc::Status status = stream->Finish();
  EXPECT_TRUE(status.ok()) << status.error_message();
  for (int k = 0; k < kSessions; ++k) EXPECT_EQ(frames[static_cast<uint32_t>(k)], 2) << "key " << k;
  EXPECT_GE(messages, 4);  // 3.3 MB of headers alone
}

TEST(StreamGroup, ARefusedCommandEndsOnlyItself) {
  TestServer t;
  LiveGroup group(t.channel());
  group.send({{1, open_command(7, 0, 30)}});
  ASSERT_TRUE(group.wait([](const auto& keys) { return keys.count(1) && keys.at(1).frames.size() >= 2; }));
  v1::StreamRequest bad_fps = open_command(8, 0, -1), pause, empty;
  pause.mutable_pause();
  group.send({{2, bad_fps}, {1, open_command(9, 0)}, {9, pause}});
  group.send({});
  ASSERT_TRUE(group.wait([](const auto& keys) {
    return keys.count(2) && keys.count(1) && keys.count(9) && keys.count(0) &&
           !keys.at(2).errors.empty() && !keys.at(1).errors.empty() && !keys.at(9).errors.empty() &&
           !keys.at(0).errors.empty();
  }));
  const KeyEvents two = group.key(2), one = group.key(1), nine = group.key(9), none = group.key(0);
  EXPECT_EQ(two.errors[0].code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(two.errors[0].message().find("open.fps"), std::string::npos) << two.errors[0].message();
  EXPECT_TRUE(two.headers.empty());
  EXPECT_EQ(one.errors[0].code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(one.errors[0].message().find(one.headers.at(0).session_id()), std::string::npos)
      << one.errors[0].message();
  EXPECT_EQ(nine.errors[0].code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(nine.errors[0].message().find("key 9"), std::string::npos) << nine.errors[0].message();
  EXPECT_NE(none.errors[0].message().find("commands"), std::string::npos) << none.errors[0].message();
  EXPECT_EQ(t.server().sessions().size(), 1u);

  // Key 1 runs on; stopped, its key opens a new session.
  const size_t before = group.key(1).frames.size();
  ASSERT_TRUE(group.wait([&](const auto& keys) { return keys.at(1).frames.size() >= before + 2; }));
  group.send({{1, stop_command()}});
  ASSERT_TRUE(group.wait([](const auto& keys) { return ended(keys.at(1)); }));
  EXPECT_EQ(group.key(1).ends[0].reason(), v1::END_REASON_STOPPED);
  group.send({{1, open_command(10, 3)}});
  ASSERT_TRUE(group.wait([](const auto& keys) { return keys.at(1).ends.size() == 2; }));
  const KeyEvents again = group.key(1);
  ASSERT_EQ(again.headers.size(), 2u);
  EXPECT_NE(again.headers[1].session_id(), again.headers[0].session_id());
  EXPECT_EQ(again.ends[1].reason(), v1::END_REASON_MAX_FRAMES);
  EXPECT_EQ(again.frames.back().index(), 2);
  EXPECT_TRUE(group.finish().ok());
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
}

TEST(StreamGroup, EachSessionCountsAgainstTheSessionCap) {
  TestServer t([](server::ServerConfig& c) { c.max_sessions = 3; });
  LiveStream stream(t.channel(), v1::OpenSession());
  ASSERT_TRUE(stream.wait_frames(1));
  LiveGroup group(t.channel());
  group.send({{0, open_command(1, 0)}, {1, open_command(2, 0)}, {2, open_command(3, 0)}});
  ASSERT_TRUE(group.wait([](const auto& keys) {
    return keys.size() == 3 && !keys.at(2).errors.empty();
  }));
  EXPECT_EQ(group.key(0).headers.size(), 1u);
  EXPECT_EQ(group.key(1).headers.size(), 1u);
  EXPECT_EQ(group.key(2).errors[0].code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(group.key(2).errors[0].message().find("session cap (3)"), std::string::npos);
  EXPECT_TRUE(group.finish().ok());
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 1; }));  // the Stream's
}

// A client that never reads: its writes stall and each session holds at most two frames (one in
// the message in flight, one waiting, replaced by newer ones and counted as dropped).
TEST(StreamGroup, AClientThatNeverReadsHoldsAtMostTwoFramesPerSession) {
  TestServer t;
  auto stub = v1::MotionSynthesis::NewStub(small_window_channel(t));
  grpc::ClientContext ctx;
  auto stream = stub->StreamGroup(&ctx);
  v1::GroupRequest opens;
  for (uint32_t k = 0; k < 3; ++k) {
    auto* c = opens.add_commands();
    c->set_key(k);
    *c->mutable_command() = open_command(k + 1, 0, 240);
  }
  ASSERT_TRUE(stream->Write(opens));
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == 3; }));
  const auto members = t.server().sessions().all();
  auto sent = [&] {
    int64_t n = 0;
    for (const auto& m : members) n += m->stats().frames_sent;
    return n;
  };
  // A session that reads, at the same fps, is the server's clock: the group has stalled once it
  // sent nothing while the clock ran 60 frames (maybe before its first frame: the three headers,
  // each with the skeleton, may fill the client's window alone).
  v1::OpenSession clock_open;
  clock_open.set_fps(240);
  LiveStream clock(t.channel(), clock_open);
  ASSERT_TRUE(clock.wait_frames(1));
  for (int64_t last = -1, tries = 0;; ++tries) {
    ASSERT_LT(tries, 100) << "the group's writes never stalled";
    const int64_t now = sent();
    if (now == last) break;
    last = now;
    ASSERT_TRUE(clock.wait_index(clock.last_index() + 60));
  }
  std::vector<server::LiveSession::Stats> a;
  for (const auto& m : members) a.push_back(m->stats());
  ASSERT_TRUE(clock.wait_index(clock.last_index() + 60));
  for (size_t i = 0; i < members.size(); ++i) {
    const auto b = members[i]->stats();
    EXPECT_EQ(b.frames_sent, a[i].frames_sent);
    EXPECT_LE(b.buffered_frames, 2);
    EXPECT_GT(b.frames_dropped, a[i].frames_dropped);  // time goes on, frames are dropped
  }
  ctx.TryCancel();
  stream->Finish();
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 1; }));  // the clock's
  EXPECT_TRUE(eventually([&] { return t.server().scheduler().size() == 1; }));
}

TEST(StreamGroup, ShutdownEndsEverySessionThenUnavailable) {
  TestServer t;
  LiveGroup group(t.channel());
  group.send({{0, open_command(1, 0, 30)}, {1, open_command(2, 0)}});
  ASSERT_TRUE(group.wait([](const auto& keys) {
    return keys.size() == 2 && !keys.at(0).frames.empty() && !keys.at(1).frames.empty();
  }));
  t.server().shutdown(std::chrono::seconds(3));
  const grpc::Status status = group.finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
  for (uint32_t k = 0; k < 2; ++k) {
    const KeyEvents e = group.key(k);
    ASSERT_EQ(e.ends.size(), 1u) << "key " << k;
    EXPECT_EQ(e.ends[0].reason(), v1::END_REASON_SHUTDOWN);
    EXPECT_EQ(e.ends[0].frames(), static_cast<int64_t>(e.frames.size())) << "key " << k;
  }
  EXPECT_EQ(t.server().sessions().size(), 0u);
}

TEST(StreamGroup, DisconnectFreesEverySessionAndTheCallIsCounted) {
  TestServer t;
  {
    LiveGroup group(t.channel());
    group.send({{0, open_command(1, 0)}, {1, open_command(2, 0, 30)}});
    ASSERT_TRUE(group.wait([](const auto& keys) { return keys.size() == 2 && !keys.at(1).frames.empty(); }));
    EXPECT_EQ(t.server().sessions().size(), 2u);
  }  // cancelled
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  EXPECT_TRUE(eventually([&] { return t.server().scheduler().size() == 0; }));
  EXPECT_EQ(t.server().registry().get("v1")->sessions.load(), 0);
  LiveGroup done(t.channel());
  done.send({{0, open_command(1, 2)}});
  ASSERT_TRUE(done.wait([](const auto& keys) { return keys.count(0) && ended(keys.at(0)); }));
  ASSERT_TRUE(done.finish().ok());
  const auto series = [](const std::string& code) {
    return "motion_rpcs_total{code=\"" + code + "\",method=\"motion.v1.MotionSynthesis/StreamGroup\"}";
  };
  std::string text;
  ASSERT_TRUE(eventually([&] {
    text = http_get(t.metrics_port(), "/metrics");
    return text.find(series("OK")) != std::string::npos &&
           text.find(series("CANCELLED")) != std::string::npos;
  }));
  EXPECT_EQ(sample(text, series("OK")), 1);
  EXPECT_EQ(sample(text, series("CANCELLED")), 1);
}

TEST(StreamGroup, AnIdleGroupIsCancelledWithAllItsSessions) {
  TestServer t([](server::ServerConfig& c) { c.idle_timeout_seconds = 0.5; });
  LiveGroup group(t.channel());
  v1::StreamRequest pause;
  pause.mutable_pause();
  group.send({{0, open_command(1, 0, 30)}, {1, open_command(2, 0, 30)}});
  ASSERT_TRUE(group.wait([](const auto& keys) { return keys.size() == 2 && !keys.at(1).frames.empty(); }));
  group.send({{0, pause}, {1, pause}});  // nothing moves in either direction from now on
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  EXPECT_EQ(group.finish().error_code(), grpc::StatusCode::CANCELLED);
}

}  // namespace
}  // namespace motion::test
