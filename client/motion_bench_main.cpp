// motion-bench: load generator for motion-server. Opens N concurrent Stream sessions (one
// client thread each), measures delivered frames/s and, for paced sessions, frame lateness
// (receipt time - the frame's due_time; client and server share this machine's clock).
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <iostream>
#include <mutex>
#include <thread>
#include <vector>

#include "client/connection.h"
#include "motion/v1/motion.grpc.pb.h"

namespace v1 = motion::v1;
using SysClock = std::chrono::system_clock;

namespace {

struct Result {
  int64_t frames_in_window = 0;
  int64_t gaps = 0;  // missing indices (dropped frames)
  std::vector<double> lateness;  // seconds, frames in the window (paced only)
  grpc::Status status;
};

double seconds_since_epoch(const google::protobuf::Timestamp& t) {
  return static_cast<double>(t.seconds()) + t.nanos() * 1e-9;
}

double now_seconds() {
  return std::chrono::duration<double>(SysClock::now().time_since_epoch()).count();
}

double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

void run_session(const std::shared_ptr<grpc::Channel>& channel, double fps, double window_start,
                 double window_end, int index, Result& out) {
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  auto stream = stub->Stream(&ctx);
  v1::StreamRequest open;
  open.mutable_open()->set_fps(fps);
  open.mutable_open()->set_rng_seed(static_cast<uint64_t>(index) + 1);
  stream->Write(open);
  v1::StreamResponse msg;
  int64_t last_index = -1;
  bool stopping = false;
  while (stream->Read(&msg)) {
    if (msg.has_end()) {
      stream->WritesDone();
      continue;
    }
    if (!msg.has_frame()) continue;
    const double now = now_seconds();
    const auto& f = msg.frame();
    if (last_index >= 0 && f.index() != last_index + 1) out.gaps += f.index() - last_index - 1;
    last_index = f.index();
    if (now >= window_start && now < window_end) {
      ++out.frames_in_window;
      if (f.has_due_time()) out.lateness.push_back(now - seconds_since_epoch(f.due_time()));
    }
    if (now >= window_end && !stopping) {
      stopping = true;
      v1::StreamRequest stop;
      stop.mutable_stop();
      stream->Write(stop);
    }
  }
  out.status = stream->Finish();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"motion-bench: concurrent streaming sessions against motion-server"};
  motion::client::ConnectionOptions conn;
  int sessions = 100;
  double fps = 0, seconds = 10, warmup = 2;
  app.add_option("--server", conn.server, "server address HOST:PORT")->capture_default_str();
  app.add_flag("--tls", conn.tls, "use TLS");
  app.add_option("--ca-cert", conn.ca_cert, "PEM root certificates for TLS");
  app.add_option("--sessions", sessions, "concurrent streams")->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--fps", fps, "pace of each stream (0: unpaced)")->capture_default_str();
  app.add_option("--seconds", seconds, "measurement window")->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--warmup", warmup, "seconds before the window opens")->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);

  std::shared_ptr<grpc::Channel> channel;
  try {
    channel = motion::client::make_channel(conn);
  } catch (const std::exception& e) {
    std::cerr << "motion-bench: " << e.what() << "\n";
    return 2;
  }
  const double start = now_seconds();
  const double window_start = start + warmup, window_end = window_start + seconds;
  std::vector<Result> results(static_cast<size_t>(sessions));
  std::vector<std::thread> threads;
  for (int i = 0; i < sessions; ++i)
    threads.emplace_back(run_session, channel, fps, window_start, window_end, i,
                         std::ref(results[static_cast<size_t>(i)]));
  for (auto& t : threads) t.join();

  int64_t frames = 0, gaps = 0, failed = 0;
  std::vector<double> lateness;
  for (auto& r : results) {
    frames += r.frames_in_window;
    gaps += r.gaps;
    lateness.insert(lateness.end(), r.lateness.begin(), r.lateness.end());
    if (!r.status.ok()) {
      if (failed == 0) std::cerr << "motion-bench: " << motion::client::describe(r.status) << "\n";
      ++failed;
    }
  }
  std::cout << fmt::format("sessions {} fps {} window {:.1f} s: {} frames, {:.0f} frames/s total, "
                           "{:.1f} frames/s per session, {} dropped, {} failed\n",
                           sessions, fps, seconds, frames, frames / seconds,
                           frames / seconds / sessions, gaps, failed);
  if (!lateness.empty()) {
    const double p50 = percentile(lateness, 0.50), p99 = percentile(lateness, 0.99),
                 worst = *std::max_element(lateness.begin(), lateness.end());
    std::cout << fmt::format("lateness (receipt - due) over {} frames: p50 {:.2f} ms, p99 {:.2f} ms, "
                             "max {:.2f} ms\n",
                             lateness.size(), p50 * 1e3, p99 * 1e3, worst * 1e3);
  }
  return failed > 0 ? 1 : 0;
}
