// motion-train's command line: what --resume refuses, named.
#include <gtest/gtest.h>

#include <string>

#include "tests/run_tool.h"

namespace motion {
namespace {

const std::string kTool = MOTION_BINARY_DIR "/model/tools/motion-train";

int run(const std::string& args, std::string& output) { return test::run_tool(kTool, args, output); }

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
