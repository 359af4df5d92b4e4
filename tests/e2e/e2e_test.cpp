// End to end: the real motion-server and motionctl binaries as separate processes. motionctl
// writes a BVH through `stream --out`; the project's BVH reader reads it back.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "model/data/bvh.h"

extern char** environ;
namespace fs = std::filesystem;

namespace {

int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

// Starts `args` with stdout and stderr sent to `log`; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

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

class EndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("motion-e2e-" + std::to_string(std::random_device{}()));
    fs::create_directories(dir_);
    address_ = "127.0.0.1:" + std::to_string(free_port());
    server_ = spawn({std::string(MOTION_BINARY_DIR) + "/server/motion-server", "--listen", address_,
                     "--metrics", "127.0.0.1:" + std::to_string(free_port()), "--models-root",
                     std::string(MOTION_SOURCE_DIR) + "/models", "--inference-threads", "1",
                     "--shutdown-deadline", "2"},
                    (dir_ / "server.log").string());
    ASSERT_GT(server_, 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (ctl({"health"}) != 0) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << slurp((dir_ / "server.log").string());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  void TearDown() override {
    if (server_ > 0) {
      kill(server_, SIGTERM);
      wait_exit(server_);
    }
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  // Runs motionctl --server <address> args...; output in dir_/ctl.log.
  int ctl(std::vector<std::string> args) {
    args.insert(args.begin(), {std::string(MOTION_BINARY_DIR) + "/client/motionctl", "--server", address_});
    return wait_exit(spawn(args, (dir_ / "ctl.log").string()));
  }
  std::string ctl_output() { return slurp((dir_ / "ctl.log").string()); }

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
  // The same request gives the same file (seeded noise).
  const std::string again = (dir_ / "again.bvh").string();
  ASSERT_EQ(ctl({"stream", "--frames", "90", "--rng-seed", "7", "--out", again}), 0) << ctl_output();
  EXPECT_EQ(slurp(out), slurp(again));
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
  EXPECT_NE(ctl(std::vector<std::string>{"stream", "--format", "bogus"}), 0);
}

TEST_F(EndToEnd, SigtermShutsDownGracefully) {
  kill(server_, SIGTERM);
  EXPECT_EQ(wait_exit(server_), 0) << slurp((dir_ / "server.log").string());
  server_ = -1;
  EXPECT_NE(slurp((dir_ / "server.log").string()).find("shutdown complete"), std::string::npos);
  EXPECT_EQ(ctl({"health"}), 3);  // nobody listening: UNAVAILABLE
}

}  // namespace
