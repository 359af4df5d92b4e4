#pragma once
// A temporary path of this test process's own: two build trees (or two ctest jobs) running the
// same test at once never share it. Every such path lies in one directory per process, removed
// when the process exits, so runs leave no checkpoints behind in the temp dir.
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace motion::test {

namespace detail {
struct ProcessTempDir {
  const pid_t owner = ::getpid();
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("motion-test-" + std::to_string(owner));
  ProcessTempDir() { std::filesystem::create_directories(path); }
  ~ProcessTempDir() {
    std::error_code ignored;
    if (::getpid() == owner) std::filesystem::remove_all(path, ignored);  // not from a forked child
  }
};
}  // namespace detail

inline std::filesystem::path temp_path(const std::string& name) {
  static const detail::ProcessTempDir dir;
  return dir.path / name;
}

}  // namespace motion::test
