// motion-train's command line: what --resume refuses, named.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <sys/wait.h>

namespace motion {
namespace {

const std::string kTool = MOTION_BINARY_DIR "/model/tools/motion-train";

// Runs the tool; returns its exit code and stdout+stderr.
int run(const std::string& args, std::string& output) {
  std::FILE* p = popen((kTool + " " + args + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  output.clear();
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) output.append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(TrainCli, ResumeRefusesDataAndModelFlagsByName) {
  std::string out;
  const std::string dir = ::testing::TempDir() + "/train_cli_never_written";
  EXPECT_NE(run("--resume " + dir + " --out " + dir + " --latent 8 --rotation euler --steps 10", out), 0);
  EXPECT_NE(out.find("--rotation, --latent may not be given"), std::string::npos) << out;
  // [train] flags are accepted: the run then fails only because there is nothing to resume.
  EXPECT_NE(run("--resume " + dir + " --out " + dir + " --steps 10 --lr-vae 1e-4", out), 0);
  EXPECT_EQ(out.find("may not be given"), std::string::npos) << out;
  EXPECT_NE(out.find(dir), std::string::npos) << out;
}

}  // namespace
}  // namespace motion
