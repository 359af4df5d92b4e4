// motion-train's command line: what --resume and --from refuse, named, and a fine-tuning stage
// of the shipped model, which has no trainer state.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/run_tool.h"
#include "tests/temp_path.h"

namespace motion {
namespace {

const std::string kTool = MOTION_BINARY_DIR "/model/tools/motion-train";

int run(const std::string& args, std::string& output) { return test::run_tool(kTool, args, output); }

TEST(TrainCli, ResumeRefusesDataAndModelFlagsByName) {
  std::string out;
  const std::string dir = test::temp_path("train_cli_never_written").string();
  EXPECT_NE(run("--resume " + dir + " --out " + dir + " --latent 8 --rotation euler --steps 10", out), 0);
  EXPECT_NE(out.find("--rotation, --latent may not be given"), std::string::npos) << out;
  // [train] flags are accepted: the run then fails only because there is nothing to resume.
  EXPECT_NE(run("--resume " + dir + " --out " + dir + " --steps 10 --lr-vae 1e-4", out), 0);
  EXPECT_EQ(out.find("may not be given"), std::string::npos) << out;
  EXPECT_NE(out.find(dir), std::string::npos) << out;
}

TEST(TrainCli, FromRefusesDataAndModelFlagsAndResume) {
  std::string out;
  const std::string dir = test::temp_path("train_cli_never_written").string();
  EXPECT_NE(run("--from " + dir + " --out " + dir + " --variant gru --steps 10", out), 0);
  EXPECT_NE(out.find("--from continues a run"), std::string::npos) << out;
  EXPECT_NE(out.find("--variant may not be given"), std::string::npos) << out;
  EXPECT_NE(run("--from " + dir + " --resume " + dir + " --out " + dir, out), 0);
  EXPECT_NE(out.find("excludes"), std::string::npos) << out;
}

TEST(TrainCli, FineTunesTheShippedModel) {
  std::string out;
  const std::string shipped = MOTION_SOURCE_DIR "/models/default";
  const std::string dir = test::temp_path("train_cli_from_default").string();
  const std::string data = std::string(" --data ") + MOTION_DATA_DIR + "/cmu";
  std::ifstream manifest(shipped + "/manifest.json");
  const int steps = nlohmann::json::parse(manifest).at("training").at("step").get<int>() + 2;
  const std::string stage = "--from " + shipped + " --out " + dir + " --steps " + std::to_string(steps);
  // A misspelt choice is named, with the allowed ones, before anything trains.
  EXPECT_EQ(run(stage + " --recovery-match bdy" + data, out), 2);
  EXPECT_NE(out.find("--recovery-match: recovery_match 'bdy' is not one of all, body"), std::string::npos) << out;
  ASSERT_EQ(run(stage + " --threads 1 --progress json --recovery-match body --recovery-chain false" + data, out), 0)
      << out;
  EXPECT_NE(out.find("\"event\":\"done\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"step\":" + std::to_string(steps)), std::string::npos) << out;
}

}  // namespace
}  // namespace motion
