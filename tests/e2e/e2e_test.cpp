// End to end: the real motion-server and motionctl binaries as separate processes. motionctl
// writes a BVH through `stream --out`; the project's BVH reader reads it back.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "model/data/bvh.h"
#include "model/data/kinematics.h"
#include "tests/spawn_process.h"

namespace fs = std::filesystem;
using motion::test::spawn;

namespace {

// Lower bounds for 90 streamed frames (3 s at 30 fps) of the shipped model, far below what it
// does (rng seed 7, 2026-12-25: the pelvis travels 10.1 m, and every frame moves some joint
// 2.6 cm or more relative to the pelvis) and far above what a still or frozen body does (0).
constexpr double kMinTravelMetres = 0.5;
constexpr double kMinPoseChangeMetres = 1e-3;

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int count_of(const std::string& text, const std::string& needle) {
  int n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

// The port a server logged for `what` ("listening on" or "metrics on"): "... (port N)".
int logged_port(const std::string& log, const std::string& what) {
  const size_t at = log.find(what);
  if (at == std::string::npos) return 0;
  const size_t port = log.find("(port ", at);
  return port == std::string::npos ? 0 : std::atoi(log.c_str() + port + 6);
}

// Each test gets its own directory and a motion-server on ports it chose itself (port 0) and
// logged, so parallel test runs never race for a port.
class EndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("motion-e2e-" + std::to_string(getpid()) + "-" + std::to_string(std::random_device{}()));
    fs::create_directories(dir_);
    if (!custom_server_) start_server({});
  }
  void TearDown() override {
    stop_server();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  // Starts motion-server with `extra` flags and waits until it is healthy; `ctl_flags` are the
  // connection flags health checks need (TLS).
  void start_server(const std::vector<std::string>& extra, const std::vector<std::string>& ctl_flags = {}) {
    std::vector<std::string> args = {std::string(MOTION_BINARY_DIR) + "/server/motion-server",
                                     "--listen", "127.0.0.1:0", "--metrics", "127.0.0.1:0",
                                     "--models-root", std::string(MOTION_SOURCE_DIR) + "/models",
                                     "--inference-threads", "1", "--shutdown-deadline", "2"};
    args.insert(args.end(), extra.begin(), extra.end());
    server_ = spawn(args, log_path());
    ASSERT_GT(server_, 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);  // hang guard
    for (int port = 0; (port = logged_port(server_log(), "listening on")) == 0;) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << server_log();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    address_ = "127.0.0.1:" + std::to_string(logged_port(server_log(), "listening on"));
    std::vector<std::string> health = ctl_flags;
    health.push_back("health");
    while (ctl(health) != 0) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << server_log();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  void stop_server() {
    if (server_ > 0) {
      kill(server_, SIGTERM);
      wait_exit(server_);
      server_ = -1;
    }
  }
  std::string log_path() const { return (dir_ / "server.log").string(); }
  std::string server_log() const { return slurp(log_path()); }
  // Runs motionctl --server <address> args...; output in dir_/ctl.log.
  int ctl(std::vector<std::string> args) {
    args.insert(args.begin(), {std::string(MOTION_BINARY_DIR) + "/client/motionctl", "--server", address_});
    return wait_exit(spawn(args, (dir_ / "ctl.log").string()));
  }
  std::string ctl_output() { return slurp((dir_ / "ctl.log").string()); }

  bool custom_server_ = false;  // the test starts its own server
  fs::path dir_;
  std::string address_;
  pid_t server_ = -1;
};

TEST_F(EndToEnd, StreamToBvhAndReadItBack) {
  const std::string out = (dir_ / "walk.bvh").string();
  ASSERT_EQ(ctl({"stream", "--frames", "90", "--rng-seed", "7", "--out", out}), 0) << ctl_output();
  const motion::Motion m = motion::read_bvh(out);
  EXPECT_EQ(m.frames, 90);
  EXPECT_GT(m.skeleton.joints.size(), 1u);
  EXPECT_EQ(m.values.size(), static_cast<size_t>(90 * m.skeleton.channel_count()));
  for (double v : m.values) ASSERT_TRUE(std::isfinite(v));
  // It is motion: the pelvis travels over the ground and the body changes pose frame to frame
  // (a server streaming zeros or one pose repeated fails both).
  const std::vector<double> p = motion::joint_positions(m);  // metres, frames x joints x 3, y up
  const size_t joints = m.skeleton.joints.size();
  const auto at = [&](int frame, size_t joint, int axis) { return p[(frame * joints + joint) * 3 + axis]; };
  const double travel = std::hypot(at(89, 0, 0) - at(0, 0, 0), at(89, 0, 2) - at(0, 0, 2));
  EXPECT_GT(travel, kMinTravelMetres) << "the pelvis moved " << travel << " m in 3 s";
  for (int f = 1; f < m.frames; ++f) {
    double change = 0;  // the largest joint move relative to the pelvis
    for (size_t j = 1; j < joints; ++j)
      for (int a = 0; a < 3; ++a)
        change = std::max(change, std::abs((at(f, j, a) - at(f, 0, a)) - (at(f - 1, j, a) - at(f - 1, 0, a))));
    EXPECT_GT(change, kMinPoseChangeMetres) << "frame " << f << " repeats frame " << f - 1 << "'s pose";
  }
  // The same request gives the same file (seeded noise).
  const std::string again = (dir_ / "again.bvh").string();
  ASSERT_EQ(ctl({"stream", "--frames", "90", "--rng-seed", "7", "--out", again}), 0) << ctl_output();
  EXPECT_EQ(slurp(out), slurp(again));
}

// motion-bench's sessions (callback reactors) against the real server: unpaced, every session
// delivers frames, stops after the window and ends OK, and the server's CPU per frame is read
// from /metrics; paced at 30 fps, the frames of the window arrive at that rate with lateness.
TEST_F(EndToEnd, BenchStreamsUnpacedAndPaced) {
  const std::string bench = std::string(MOTION_BINARY_DIR) + "/client/motion-bench";
  const std::string metrics = "127.0.0.1:" + std::to_string(logged_port(server_log(), "metrics on"));
  const std::string out = (dir_ / "bench.log").string();
  ASSERT_EQ(wait_exit(spawn({bench, "--server", address_, "--metrics", metrics, "--sessions", "4",
                             "--seconds", "1", "--warmup", "0.5"}, out)), 0) << slurp(out);
  std::string log = slurp(out);
  long frames = 0;
  ASSERT_EQ(std::sscanf(log.c_str(), "sessions 4 fps 0 window 1.0 s: %ld frames", &frames), 1) << log;
  EXPECT_GT(frames, 40) << log;  // unpaced: far more than a paced 30 per session
  EXPECT_NE(log.find(" 0 dropped, 0 failed"), std::string::npos) << log;
  EXPECT_NE(log.find("outside the window (sessions opening and stopping): 0 dropped"), std::string::npos) << log;
  EXPECT_NE(log.find("us per delivered frame"), std::string::npos) << log;
  EXPECT_NE(log.find("motion-bench CPU "), std::string::npos) << log;
  ASSERT_EQ(wait_exit(spawn({bench, "--server", address_, "--sessions", "3", "--fps", "30",
                             "--seconds", "2", "--warmup", "0.5"}, out)), 0) << slurp(out);
  log = slurp(out);
  ASSERT_EQ(std::sscanf(log.c_str(), "sessions 3 fps 30 window 2.0 s: %ld frames", &frames), 1) << log;
  EXPECT_NEAR(frames, 3 * 30 * 2, 3 * 3) << log;
  EXPECT_NE(log.find("lateness (receipt - due) over"), std::string::npos) << log;
  // The same through StreamGroup calls, two sessions each.
  ASSERT_EQ(wait_exit(spawn({bench, "--server", address_, "--sessions", "4", "--group", "2",
                             "--fps", "30", "--seconds", "2", "--warmup", "0.5"}, out)), 0) << slurp(out);
  log = slurp(out);
  ASSERT_EQ(std::sscanf(log.c_str(), "sessions 4 (StreamGroup calls of 2) fps 30 window 2.0 s: %ld frames",
                        &frames), 1) << log;
  EXPECT_NEAR(frames, 4 * 30 * 2, 4 * 3) << log;
  EXPECT_NE(log.find(" 0 failed"), std::string::npos) << log;
  EXPECT_NE(log.find("lateness (receipt - due) over"), std::string::npos) << log;
}

TEST_F(EndToEnd, OtherVerbsAndErrors) {
  ASSERT_EQ(ctl({"models", "list"}), 0) << ctl_output();
  EXPECT_NE(ctl_output().find("default"), std::string::npos) << ctl_output();
  ASSERT_EQ(ctl({"models", "get"}), 0) << ctl_output();
  EXPECT_NE(ctl_output().find("joints"), std::string::npos) << ctl_output();
  ASSERT_EQ(ctl({"stream", "--frames", "3", "--format", "positions"}), 0) << ctl_output();
  EXPECT_NE(ctl_output().find("# index time"), std::string::npos);
  ASSERT_EQ(ctl({"generate", "--count", "2", "--frames", "20", "--out-dir", (dir_ / "clips").string()}), 0)
      << ctl_output();
  EXPECT_EQ(motion::read_bvh((dir_ / "clips" / "sequence_001.bvh").string()).frames, 20);

  EXPECT_EQ(ctl({"stream", "--model", "no-such-model", "--frames", "3"}), 2);
  EXPECT_NE(ctl_output().find("NOT_FOUND"), std::string::npos) << ctl_output();
  EXPECT_EQ(ctl({"stream", "--fps", "-1", "--frames", "3"}), 2);
  EXPECT_NE(ctl_output().find("open.fps"), std::string::npos) << ctl_output();
  EXPECT_EQ(ctl({"models", "activate", "nope"}), 2);
  // Refusals exit 3: over the Generate size cap, and a deadline that has passed.
  EXPECT_EQ(ctl({"generate", "--count", "1000", "--frames", "100000"}), 3) << ctl_output();
  EXPECT_NE(ctl_output().find("RESOURCE_EXHAUSTED"), std::string::npos) << ctl_output();
  EXPECT_EQ(ctl({"--timeout", "0.000001", "models", "list"}), 3) << ctl_output();
  EXPECT_NE(ctl_output().find("DEADLINE_EXCEEDED"), std::string::npos) << ctl_output();
  EXPECT_EQ(ctl(std::vector<std::string>{"stream", "--format", "bogus"}), 2);  // not a crash
}

// SIGTERM with streams running: each gets SessionEnd(SHUTDOWN), motionctl reports UNAVAILABLE
// (exit 3), the server exits 0 and then nobody listens.
TEST_F(EndToEnd, SigtermWithLiveStreamsShutsDownGracefully) {
  std::vector<pid_t> clients;
  for (int i = 0; i < 2; ++i)
    clients.push_back(spawn({std::string(MOTION_BINARY_DIR) + "/client/motionctl", "--server", address_,
                             "stream", "--frames", "0", "--fps", i ? "30" : "0", "--format", "positions"},
                            (dir_ / ("stream" + std::to_string(i) + ".log")).string()));
  // Both sessions run once the server has logged their start.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);  // hang guard
  for (std::string log; count_of(log = server_log(), "start peer") < 2;) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << log;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(server_, SIGTERM);
  EXPECT_EQ(wait_exit(server_), 0) << server_log();
  server_ = -1;
  for (size_t i = 0; i < clients.size(); ++i) {
    EXPECT_EQ(wait_exit(clients[i]), 3) << i;
    const std::string out = slurp((dir_ / ("stream" + std::to_string(i) + ".log")).string());
    EXPECT_NE(out.find("UNAVAILABLE"), std::string::npos) << out;
  }
  const std::string log = server_log();
  EXPECT_NE(log.find("shutting down: 2 live streams"), std::string::npos) << log;
  EXPECT_EQ(count_of(log, "end reason=shutdown"), 2) << log;
  EXPECT_NE(log.find("shutdown complete"), std::string::npos);
  EXPECT_EQ(ctl({"health"}), 3);  // nobody listening: UNAVAILABLE
}

// TLS with a self-signed certificate made here: motionctl connects with --tls, --ca-cert and
// --tls-server-name; without TLS, or without the CA, it does not.
class EndToEndTls : public EndToEnd {
 protected:
  void SetUp() override {
    custom_server_ = true;
    EndToEnd::SetUp();
    cert_ = (dir_ / "cert.pem").string();
    const std::string key = (dir_ / "key.pem").string();
    const std::string openssl = "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=motion-test"
                                " -addext subjectAltName=DNS:motion-test -keyout " + key + " -out " + cert_ +
                                " > " + (dir_ / "openssl.log").string() + " 2>&1";
    ASSERT_EQ(std::system(openssl.c_str()), 0) << slurp((dir_ / "openssl.log").string());
    start_server({"--tls-cert", cert_, "--tls-key", key}, tls_flags());
  }
  std::vector<std::string> tls_flags() const {
    return {"--tls", "--ca-cert", cert_, "--tls-server-name", "motion-test"};
  }
  std::string cert_;
};

TEST_F(EndToEndTls, StreamsOverTlsAndRefusesPlaintext) {
  std::vector<std::string> args = tls_flags();
  for (const char* a : {"stream", "--frames", "5", "--format", "positions"}) args.push_back(a);
  ASSERT_EQ(ctl(args), 0) << ctl_output();
  EXPECT_NE(ctl_output().find("# index time"), std::string::npos) << ctl_output();
  EXPECT_EQ(ctl({"health"}), 3) << ctl_output();                      // plaintext to a TLS port
  EXPECT_EQ(ctl({"--tls", "health"}), 3) << ctl_output();             // the system CAs do not know it
  EXPECT_EQ(ctl({"--tls", "--ca-cert", cert_, "--tls-server-name", "someone-else", "health"}), 3)
      << ctl_output();                                                 // the name does not match
}

}  // namespace
