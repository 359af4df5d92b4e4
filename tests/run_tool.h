#pragma once
// Runs one of the project's command-line tools for a CLI test.
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace motion::test {

// Runs `tool args` through the shell; returns its exit code (-1 if it did not exit) and puts its
// stdout + stderr in `output`.
inline int run_tool(const std::string& tool, const std::string& args, std::string& output) {
  std::FILE* p = popen((tool + " " + args + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  output.clear();
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) output.append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace motion::test
