#include "server/jobs/job_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace motion::server {
namespace {

// Only async-signal-safe calls between fork and exec: a failure writes errno to `report`.
[[noreturn]] void exec_child(const ChildSpec& spec, char* const* argv, char* const* envp,
                             int stdout_fd, int stderr_fd, int report) {
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);  // the server blocks SIGTERM for its sigwait thread
  signal(SIGPIPE, SIG_DFL);
  signal(SIGTERM, SIG_DFL);
  signal(SIGINT, SIG_DFL);
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  setpgid(0, 0);  // a terminal's Ctrl-C for the server is not the job's
  setpriority(PRIO_PROCESS, 0, spec.nice);
  if (dup2(stdout_fd, STDOUT_FILENO) < 0 || dup2(stderr_fd, STDERR_FILENO) < 0) {
    const int err = errno;
    (void)!write(report, &err, sizeof err);
    _exit(127);
  }
  const int devnull = open("/dev/null", O_RDONLY);
  if (devnull >= 0) dup2(devnull, STDIN_FILENO);
  execvpe(argv[0], argv, envp);
  const int err = errno;
  (void)!write(report, &err, sizeof err);
  _exit(127);
}

}  // namespace

Child spawn_child(const ChildSpec& spec) {
  std::vector<std::string> argv_s{spec.program};
  argv_s.insert(argv_s.end(), spec.args.begin(), spec.args.end());
  std::vector<std::string> env_s;
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    if (kv.rfind("OMP_NUM_THREADS=", 0) != 0 && kv.rfind("MKL_NUM_THREADS=", 0) != 0)
      env_s.push_back(kv);
  }
  env_s.push_back("OMP_NUM_THREADS=" + std::to_string(spec.threads));
  env_s.push_back("MKL_NUM_THREADS=" + std::to_string(spec.threads));
  std::vector<char*> argv, envp;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  for (auto& s : env_s) envp.push_back(s.data());
  envp.push_back(nullptr);

  const int err_fd = open(spec.stderr_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (err_fd < 0) throw std::runtime_error("cannot open " + spec.stderr_path + ": " + std::strerror(errno));
  int out[2], report[2];
  if (pipe2(out, O_CLOEXEC) != 0) {
    close(err_fd);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  if (pipe2(report, O_CLOEXEC) != 0) {
    close(err_fd), close(out[0]), close(out[1]);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  const pid_t pid = fork();
  if (pid == 0) exec_child(spec, argv.data(), envp.data(), out[1], err_fd, report[1]);
  const int fork_errno = errno;
  close(out[1]);
  close(err_fd);
  close(report[1]);
  if (pid < 0) {
    close(out[0]), close(report[0]);
    throw std::runtime_error(std::string("fork: ") + std::strerror(fork_errno));
  }
  int child_errno = 0;
  const ssize_t n = read(report[0], &child_errno, sizeof child_errno);  // EOF once exec succeeds
  close(report[0]);
  if (n == sizeof child_errno) {
    close(out[0]);
    while (waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
    }
    throw std::runtime_error("cannot run " + spec.program + ": " + std::strerror(child_errno));
  }
  return {pid, out[0], process_start_time(pid)};
}

uint64_t process_start_time(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  if (!pid || !std::getline(in, stat)) return 0;
  // "pid (comm) state ..." where comm may hold spaces and parentheses: parse after the last ')'.
  const size_t close_paren = stat.rfind(')');
  if (close_paren == std::string::npos) return 0;
  std::istringstream fields(stat.substr(close_paren + 2));
  std::string state, field;
  fields >> state;
  if (state == "Z" || state == "X") return 0;
  for (int i = 4; i < 22 && fields >> field; ++i) {
  }
  uint64_t start = 0;
  fields >> start;
  return start;
}

bool end_orphan(pid_t pid, uint64_t start_time, double grace_seconds) {
  auto alive = [&] { return start_time != 0 && process_start_time(pid) == start_time; };
  if (!alive()) return false;
  kill(pid, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_seconds);
  while (alive() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  if (alive()) kill(pid, SIGKILL);
  return true;
}

std::string file_tail(const std::string& path, size_t bytes) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return "";
  const std::streamoff size = in.tellg();
  const std::streamoff from = size > static_cast<std::streamoff>(bytes) ? size - static_cast<std::streamoff>(bytes) : 0;
  in.seekg(from);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (from > 0) {
    const size_t nl = text.find('\n');
    if (nl != std::string::npos && nl + 1 < text.size()) text.erase(0, nl + 1);
  }
  return text;
}

}  // namespace motion::server
