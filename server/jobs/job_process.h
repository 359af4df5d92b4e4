#pragma once
// Child processes of jobs: spawned niced, in their own process group, with their own thread
// budget, stdout on a pipe (JSON progress lines) and stderr in a log file; and the checks that
// find a child again after the server restarted.
#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace motion::server {

struct ChildSpec {
  std::string program;             // path, or a name searched on PATH
  std::vector<std::string> args;   // without argv[0]; the child keeps the server's working
                                   // directory, so relative paths in manifests mean the same
  std::string stderr_path;         // appended to
  int threads = 1;                 // OMP_NUM_THREADS / MKL_NUM_THREADS of the child
  int nice = 10;
};

struct Child {
  pid_t pid = 0;
  int stdout_fd = -1;              // read end; the caller closes it
  uint64_t start_time = 0;         // see process_start_time()
};

// Forks and execs. The child gets SIGTERM when the spawning thread ends (PR_SET_PDEATHSIG), so a
// killed server does not leave it training unwatched. Throws std::runtime_error when the fork or
// the exec fails (an exec failure is reported through a close-on-exec pipe).
Child spawn_child(const ChildSpec& spec);

// The process's start time (clock ticks after boot, /proc/PID/stat field 22); 0 when no such
// process exists or it is a zombie. With the pid it names a process even after pid reuse.
uint64_t process_start_time(pid_t pid);

// Ends a process the server started before a restart (not its child any more, so it cannot be
// waited for): SIGTERM, then SIGKILL after `grace_seconds`; only while `start_time` still
// matches. Returns whether it was still running.
bool end_orphan(pid_t pid, uint64_t start_time, double grace_seconds);

// The last `bytes` of a file (from the start of a line when it can), "" if unreadable.
std::string file_tail(const std::string& path, size_t bytes);

}  // namespace motion::server
