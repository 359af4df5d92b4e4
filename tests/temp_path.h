#pragma once
// A temporary path of this test process's own: two build trees (or two ctest jobs) running the
// same test at once never share it.
#include <unistd.h>

#include <filesystem>
#include <string>

namespace motion::test {

inline std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()));
}

}  // namespace motion::test
