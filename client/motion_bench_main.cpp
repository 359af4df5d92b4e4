// motion-bench: load generator for motion-server. Opens N concurrent sessions (callback reactors
// on gRPC's threads), one Stream call each or --group of them per StreamGroup call, measures
// delivered frames/s and, for paced sessions, frame lateness (receipt time - the frame's
// due_time; client and server share this machine's clock). With --metrics it reads the server's
// process_cpu_seconds_total at both ends of the window and prints the server's CPU per delivered
// frame (and always its own, which shares the cores of a server on the same machine); --ramp
// searches the largest paced session count that stays on time. Everything is measured over the window: frames dropped while the sessions open (all at
// once, a burst the steady state never sees) or stop are counted apart.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "client/connection.h"
#include "client/metrics_scrape.h"
#include "motion/v1/motion.grpc.pb.h"

namespace v1 = motion::v1;
using SysClock = std::chrono::system_clock;

namespace {

struct SessionResult {
  int64_t frames_in_window = 0;
  // Missing indices (dropped frames) among the window's frames, and among those before (while
  // the sessions open) and after it (while they stop).
  int64_t gaps = 0, gaps_outside = 0;
  std::vector<double> lateness;  // seconds, frames in the window (paced only)
  grpc::Status status;
};

struct TrialOptions {
  int sessions = 100;
  int group = 0;  // sessions per StreamGroup call; 0: one Stream call per session
  double fps = 0, seconds = 10, warmup = 2;
  std::string metrics;  // the server's /metrics HOST:PORT; empty = no CPU figure
};

// What one run of `sessions` concurrent streams measured over the window.
struct Trial {
  int64_t frames = 0, dropped = 0, dropped_outside = 0, failed = 0;
  std::string first_error;
  std::vector<double> lateness;  // seconds
  std::optional<double> server_cpu_seconds;  // process_cpu_seconds_total over the window
  std::string cpu_error;
  double client_cpu_seconds = 0;  // this process (it shares the machine with a local server)
};

double seconds_since_epoch(const google::protobuf::Timestamp& t) {
  return static_cast<double>(t.seconds()) + t.nanos() * 1e-9;
}

double now_seconds() {
  return std::chrono::duration<double>(SysClock::now().time_since_epoch()).count();
}

// User and system CPU of this process so far.
double own_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + t.tv_usec * 1e-6; };
  return seconds(u.ru_utime) + seconds(u.ru_stime);
}

void sleep_until_seconds(double t) {
  std::this_thread::sleep_for(std::chrono::duration<double>(std::max(0.0, t - now_seconds())));
}

double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The window's share of one session's frames: what it counts of each frame that arrives.
class FrameCounter {
 public:
  FrameCounter(double window_start, double window_end, SessionResult& out)
      : window_start_(window_start), window_end_(window_end), out_(out) {}
  // True once the window has ended.
  bool count(const v1::Frame& f, double now) {
    const int64_t gap = last_index_ >= 0 ? f.index() - last_index_ - 1 : 0;
    last_index_ = f.index();
    if (now >= window_start_ && now < window_end_) {
      out_.gaps += gap;
      ++out_.frames_in_window;
      if (f.has_due_time()) out_.lateness.push_back(now - seconds_since_epoch(f.due_time()));
    } else {
      out_.gaps_outside += gap;
    }
    return now >= window_end_;
  }
  SessionResult& result() { return out_; }

 private:
  const double window_start_, window_end_;
  SessionResult& out_;  // written on gRPC's threads, one read at a time
  int64_t last_index_ = -1;
};

// The open of the bench's session `index` (its noise seed index + 1, so runs repeat).
v1::OpenSession bench_open(double fps, int index) {
  v1::OpenSession open;
  open.set_fps(fps);
  open.set_rng_seed(static_cast<uint64_t>(index) + 1);
  return open;
}

// The write side both bench reactors share: the open, then (once each, when no write is in
// flight) the stop and WritesDone.
template <typename Request, typename Response>
class BenchWrites : public grpc::ClientBidiReactor<Request, Response> {
 public:
  void wait() {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return done_; });
  }

 protected:
  void start(Request* open) {
    writing_ = true;
    this->StartWrite(open);
    this->StartRead(&msg_);
    this->StartCall();
  }
  // Asks for the stop message or WritesDone (once each), written when no write is in flight.
  void request(bool& wanted) {
    std::unique_lock<std::mutex> lock(mu_);
    if (wanted) return;
    wanted = true;
    next_write_locked(lock);
  }
  void OnWriteDone(bool ok) override {
    std::unique_lock<std::mutex> lock(mu_);
    writing_ = false;
    if (ok) next_write_locked(lock);
  }
  void done() {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
    cv_.notify_all();
  }

  grpc::ClientContext ctx_;
  Request stop_;
  Response msg_;
  bool stop_wanted_ = false, writes_done_ = false;

 private:
  void next_write_locked(std::unique_lock<std::mutex>& lock) {
    if (writing_) return;
    if (stop_wanted_ && !stop_sent_) {
      stop_sent_ = writing_ = true;
      lock.unlock();
      this->StartWrite(&stop_);
    } else if (writes_done_ && !writes_done_sent_) {
      writes_done_sent_ = writing_ = true;
      lock.unlock();
      this->StartWritesDone();
    }
  }

  std::mutex mu_;  // the write state and done_
  std::condition_variable cv_;
  bool writing_ = false, stop_sent_ = false, writes_done_sent_ = false, done_ = false;
};

// One session as a callback reactor: gRPC's own threads read every session's frames. With a
// blocking client thread per session (the first version), 400 threads on two cores were at times
// not scheduled for a frame period, the server dropped the frame behind their unread write, and
// the ramp stopped at about 400 sessions whatever the server's cost: it measured the client.
class BenchSession : public BenchWrites<v1::StreamRequest, v1::StreamResponse> {
 public:
  BenchSession(v1::MotionSynthesis::Stub& stub, double fps, double window_start, double window_end,
               int index, SessionResult& out)
      : counter_(window_start, window_end, out) {
    *open_.mutable_open() = bench_open(fps, index);
    stop_.mutable_stop();
    stub.async()->Stream(&ctx_, this);
    start(&open_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) return;  // the server ended the call: OnDone follows
    if (msg_.has_end()) {
      request(writes_done_);
    } else if (msg_.has_frame() && counter_.count(msg_.frame(), now_seconds())) {
      request(stop_wanted_);
    }
    StartRead(&msg_);
  }
  void OnDone(const grpc::Status& status) override {
    counter_.result().status = status;
    done();
  }

 private:
  FrameCounter counter_;
  v1::StreamRequest open_;
};

// `sessions` sessions on one StreamGroup call, keys 0.. in one open message; results from
// `out` on. The stop for all of them goes in one message too.
class BenchGroup : public BenchWrites<v1::GroupRequest, v1::GroupResponse> {
 public:
  BenchGroup(v1::MotionSynthesis::Stub& stub, double fps, double window_start, double window_end,
             int first, int sessions, SessionResult* out)
      : ended_(static_cast<size_t>(sessions), false), running_(sessions) {
    for (int k = 0; k < sessions; ++k) {
      counters_.emplace_back(window_start, window_end, out[k]);
      auto* open = open_.add_commands();
      open->set_key(static_cast<uint32_t>(k));
      *open->mutable_command()->mutable_open() = bench_open(fps, first + k);
      auto* stop = stop_.add_commands();
      stop->set_key(static_cast<uint32_t>(k));
      stop->mutable_command()->mutable_stop();
    }
    stub.async()->StreamGroup(&ctx_, this);
    start(&open_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) return;  // the server ended the call: OnDone follows
    const double now = now_seconds();
    bool window_over = false;
    for (const v1::GroupEvent& e : msg_.events()) {
      if (e.key() >= counters_.size()) continue;
      FrameCounter& c = counters_[e.key()];
      if (e.has_frame()) {
        window_over = c.count(e.frame(), now) || window_over;
      } else if (e.has_end() || e.has_error()) {
        if (e.has_error())
          c.result().status = grpc::Status(static_cast<grpc::StatusCode>(e.error().code()),
                                           e.error().message());
        if (!ended_[e.key()]) {
          ended_[e.key()] = true;
          --running_;
        }
      }
    }
    if (window_over) request(stop_wanted_);
    if (running_ == 0) request(writes_done_);
    StartRead(&msg_);
  }
  void OnDone(const grpc::Status& status) override {
    for (FrameCounter& c : counters_)
      if (c.result().status.ok()) c.result().status = status;
    done();
  }

 private:
  std::vector<FrameCounter> counters_;
  v1::GroupRequest open_;
  std::vector<bool> ended_;  // by key: its end or a refused command has arrived
  int running_;              // keys not ended
};

Trial run_trial(const std::shared_ptr<grpc::Channel>& channel, const TrialOptions& o) {
  const double window_start = now_seconds() + o.warmup, window_end = window_start + o.seconds;
  std::vector<SessionResult> results(static_cast<size_t>(o.sessions));
  auto stub = v1::MotionSynthesis::NewStub(channel);
  std::vector<std::unique_ptr<BenchSession>> sessions;
  std::vector<std::unique_ptr<BenchGroup>> groups;
  for (int i = 0; i < o.sessions; i += std::max(o.group, 1)) {
    if (o.group == 0)
      sessions.push_back(std::make_unique<BenchSession>(*stub, o.fps, window_start, window_end, i,
                                                        results[static_cast<size_t>(i)]));
    else
      groups.push_back(std::make_unique<BenchGroup>(*stub, o.fps, window_start, window_end, i,
                                                    std::min(o.group, o.sessions - i), &results[static_cast<size_t>(i)]));
  }
  Trial t;
  // Both processes' CPU read on this thread at the window's two ends, so the CPU and the frames
  // cover one span.
  auto server_cpu = [&] { return motion::client::scrape_sample(o.metrics, "process_cpu_seconds_total"); };
  sleep_until_seconds(window_start);
  const double client_before = own_cpu_seconds();
  std::optional<double> server_before;
  try {
    if (!o.metrics.empty()) server_before = server_cpu();
  } catch (const std::exception& e) {
    t.cpu_error = e.what();
  }
  sleep_until_seconds(window_end);
  t.client_cpu_seconds = own_cpu_seconds() - client_before;
  try {
    if (server_before) t.server_cpu_seconds = server_cpu() - *server_before;
  } catch (const std::exception& e) {
    t.cpu_error = e.what();
  }
  for (auto& session : sessions) session->wait();
  for (auto& group : groups) group->wait();
  for (auto& r : results) {
    t.frames += r.frames_in_window;
    t.dropped += r.gaps;
    t.dropped_outside += r.gaps_outside;
    t.lateness.insert(t.lateness.end(), r.lateness.begin(), r.lateness.end());
    if (!r.status.ok()) {
      if (t.failed == 0) t.first_error = motion::client::describe(r.status);
      ++t.failed;
    }
  }
  return t;
}

// p99 lateness in seconds; infinity when nothing paced arrived (nothing was on time).
double p99(Trial& t) {
  return t.lateness.empty() ? std::numeric_limits<double>::infinity() : percentile(t.lateness, 0.99);
}

// CPU seconds per delivered frame in microseconds (the caller checks t.frames > 0).
double us_per_frame(double cpu_seconds, const Trial& t) { return cpu_seconds / t.frames * 1e6; }

// How the sessions travel, after their count.
std::string calls(const TrialOptions& o) {
  return o.group > 0 ? fmt::format(" (StreamGroup calls of {})", o.group) : "";
}

void print(Trial& t, const TrialOptions& o) {
  std::cout << fmt::format("sessions {}{} fps {} window {:.1f} s: {} frames, {:.0f} frames/s total, "
                           "{:.1f} frames/s per session, {} dropped, {} failed\n",
                           o.sessions, calls(o), o.fps, o.seconds, t.frames, t.frames / o.seconds,
                           t.frames / o.seconds / o.sessions, t.dropped, t.failed);
  std::cout << fmt::format("outside the window (sessions opening and stopping): {} dropped\n",
                           t.dropped_outside);
  if (t.failed > 0) std::cerr << "motion-bench: " << t.first_error << "\n";
  if (!t.lateness.empty()) {
    const double p50 = percentile(t.lateness, 0.50), late99 = p99(t),
                 worst = *std::max_element(t.lateness.begin(), t.lateness.end());
    std::cout << fmt::format("lateness (receipt - due) over {} frames: p50 {:.2f} ms, p99 {:.2f} ms, "
                             "max {:.2f} ms\n",
                             t.lateness.size(), p50 * 1e3, late99 * 1e3, worst * 1e3);
  }
  if (t.server_cpu_seconds && t.frames > 0)
    std::cout << fmt::format("server CPU {:.3f} s over the window: {:.1f} us per delivered frame\n",
                             *t.server_cpu_seconds, us_per_frame(*t.server_cpu_seconds, t));
  if (!t.cpu_error.empty()) std::cerr << "motion-bench: no server CPU figure: " << t.cpu_error << "\n";
  if (t.frames > 0)
    std::cout << fmt::format("motion-bench CPU {:.3f} s over the window: {:.1f} us per delivered frame\n",
                             t.client_cpu_seconds, us_per_frame(t.client_cpu_seconds, t));
}

// Ramp: doubles the paced session count from o.sessions while a trial holds (p99 lateness <=
// max_p99_ms, no frame of the window dropped, no failed session), then bisects between the
// largest count that held and the smallest that did not until they are `resolution` apart.
// Returns the largest count that held (0: not even the first).
int ramp(const std::shared_ptr<grpc::Channel>& channel, TrialOptions o, double max_p99_ms,
         int resolution, int max_sessions) {
  int held = 0, failed_at = 0;  // failed_at 0: no count has failed yet
  auto step = [&](int sessions) {
    o.sessions = sessions;
    Trial t = run_trial(channel, o);
    const double late99 = p99(t);
    const bool holds = t.failed == 0 && t.dropped == 0 && late99 * 1e3 <= max_p99_ms;
    std::string cpu;
    if (t.frames > 0) {
      if (t.server_cpu_seconds)
        cpu = fmt::format(", server {:.1f} us/frame", us_per_frame(*t.server_cpu_seconds, t));
      cpu += fmt::format(", motion-bench {:.1f} us/frame", us_per_frame(t.client_cpu_seconds, t));
    }
    std::cout << fmt::format("ramp: {} sessions{} at {} fps: p99 {:.2f} ms, {} dropped ({} outside "
                             "the window), {} failed, {:.0f} frames/s{}: {}\n",
                             sessions, calls(o), o.fps, late99 * 1e3, t.dropped, t.dropped_outside, t.failed,
                             t.frames / o.seconds, cpu, holds ? "holds" : "does not hold")
              << std::flush;
    (holds ? held : failed_at) = sessions;
  };
  for (int n = std::min(o.sessions, max_sessions); failed_at == 0; n = std::min(2 * n, max_sessions)) {
    step(n);
    if (n == max_sessions) break;
  }
  while (failed_at != 0 && failed_at - held > resolution) step(held + (failed_at - held) / 2);
  return held;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"motion-bench: concurrent streaming sessions against motion-server"};
  motion::client::ConnectionOptions conn;
  TrialOptions o;
  bool ramp_mode = false;
  double max_p99_ms = 15;
  int resolution = 10, max_sessions = 4000;
  app.add_option("--server", conn.server, "server address HOST:PORT")->capture_default_str();
  app.add_flag("--tls", conn.tls, "use TLS");
  app.add_option("--ca-cert", conn.ca_cert, "PEM root certificates for TLS");
  app.add_option("--sessions", o.sessions, "concurrent streams (--ramp: the first step)")
      ->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--group", o.group,
                 "sessions per StreamGroup call (their frames of a step in one message); 0: one "
                 "Stream call per session")
      ->capture_default_str()->check(CLI::Range(0, 100000));
  app.add_option("--fps", o.fps, "pace of each stream (0: unpaced; --ramp: 30)")->capture_default_str();
  app.add_option("--seconds", o.seconds, "measurement window")->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--warmup", o.warmup, "seconds before the window opens")->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--metrics", o.metrics,
                 "the server's /metrics HOST:PORT: print its CPU per delivered frame");
  app.add_flag("--ramp", ramp_mode,
               "find the largest paced session count with p99 lateness <= --max-p99-ms, no "
               "frame of the window dropped and no failed session (doubling, then bisecting)");
  app.add_option("--max-p99-ms", max_p99_ms, "--ramp: lateness bound")->capture_default_str();
  app.add_option("--resolution", resolution, "--ramp: stop bisecting this many sessions apart")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-sessions", max_sessions, "--ramp: largest count tried")
      ->capture_default_str()->check(CLI::Range(1, 100000));
  CLI11_PARSE(app, argc, argv);

  std::shared_ptr<grpc::Channel> channel;
  try {
    channel = motion::client::make_channel(conn);
  } catch (const std::exception& e) {
    std::cerr << "motion-bench: " << e.what() << "\n";
    return 2;
  }
  if (ramp_mode) {
    if (o.fps <= 0) o.fps = 30;
    const int held = ramp(channel, o, max_p99_ms, resolution, max_sessions);
    std::cout << fmt::format("ramp result: {} sessions{} at {} fps hold p99 <= {} ms with no frame "
                             "of the window dropped and no failed session\n",
                             held, calls(o), o.fps, max_p99_ms);
    return held > 0 ? 0 : 1;
  }
  Trial t = run_trial(channel, o);
  print(t, o);
  return t.failed > 0 ? 1 : 0;
}
