// A control model's session (model.control): steered by default along its own heading at its seed
// label's median speed, its target read by the network, its manifest's control checked at load.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/runtime/native_generator.h"
#include "native_fixtures.h"

namespace motion {
namespace {

const std::string& control_model() {
  static const std::string dir = testing::tiny_model("adain", "transition", true, 0, true);
  return dir;
}

double distance(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d);
}

TEST(ControlInput, ASessionKeepsItsHeadingAtItsLabelsSpeedAndReadsItsTarget) {
  const auto g = load_native_generator(control_model());
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = g->info().seed_trials.front();
  seed.frame = 5;
  SessionState s = g->start(seed, 1, 0.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  EXPECT_EQ(s.control.heading, s.heading);
  // CMU "mb" runs (tiny_config): the median root speed of the training runs.
  EXPECT_GT(s.control.speed, 1.5);
  EXPECT_LT(s.control.speed, 6.0);
  std::ifstream in(std::filesystem::path(control_model()) / "manifest.json");
  const nlohmann::json manifest = nlohmann::json::parse(in);
  EXPECT_DOUBLE_EQ(s.control.speed, manifest.at("control").at("label_speed_mps").at("run").get<double>());
  // The same state but turned towards its left: another next pose (noise 0: nothing else differs).
  SessionState turned = s;
  turned.control.heading += M_PI / 2;
  std::vector<SessionState> states = {s, turned};
  std::vector<SessionState*> p = {&states[0], &states[1]};
  std::vector<std::vector<float>> out;
  g->step(p, out);
  EXPECT_GT(distance(out[0], out[1]), 1e-4);
}

// A pose seed (as the gate's rollouts start) has no label: with its previous pose it keeps its own
// speed, without one it starts at the slowest label's.
TEST(ControlInput, APoseSeedKeepsItsOwnSpeed) {
  const auto g = load_native_generator(control_model());
  const ModelInfo& info = g->info();
  Seed at;
  at.kind = Seed::Kind::kDataset;
  at.trial = info.seed_trials.front();
  Seed pose;
  pose.kind = Seed::Kind::kPose;
  at.frame = 20;
  SessionState from = g->start(at, 1, 0.0f, StyleMode::kCurrent, OutputFormat::kChannels);
  const std::vector<float> first = g->output(from);
  pose.previous_pose.assign(first.begin(), first.end());
  std::vector<SessionState*> one = {&from};
  std::vector<std::vector<float>> out;
  g->step(one, out);
  pose.pose.assign(out[0].begin(), out[0].end());
  // The root's planar step between the two frames (its x and z position channels).
  size_t x = 0, z = 0;
  for (size_t c = 0; c < info.channel_names.size(); ++c) {
    if (info.channel_names[c].find("Xposition") != std::string::npos && !x) x = c + 1;
    if (info.channel_names[c].find("Zposition") != std::string::npos && !z) z = c + 1;
  }
  ASSERT_TRUE(x && z);
  const double step = std::hypot(pose.pose[x - 1] - pose.previous_pose[x - 1], pose.pose[z - 1] - pose.previous_pose[z - 1]);
  const SessionState s = g->start(pose, 1, 0.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  EXPECT_NEAR(s.control.speed, step * info.unit_metres * info.fps, 1e-3 * (1 + s.control.speed));
  EXPECT_GT(s.control.speed, 0.1);
  pose.previous_pose.clear();
  const SessionState still = g->start(pose, 1, 0.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  std::ifstream in(std::filesystem::path(control_model()) / "manifest.json");
  const nlohmann::json manifest = nlohmann::json::parse(in);
  EXPECT_DOUBLE_EQ(still.control.speed, manifest.at("control").at("label_speed_mps").at("run").get<double>());
}

TEST(ControlInput, AManifestWithoutItsControlIsRefusedByName) {
  const std::filesystem::path dir = test::temp_path("control_input_no_control");
  std::filesystem::remove_all(dir);
  std::filesystem::copy(control_model(), dir);
  nlohmann::json manifest;
  {
    std::ifstream in(dir / "manifest.json");
    manifest = nlohmann::json::parse(in);
  }
  manifest.erase("control");
  std::ofstream(dir / "manifest.json") << manifest.dump();
  try {
    load_native_generator(dir.string());
    FAIL() << "loaded a control model without its control";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("no control"), std::string::npos) << e.what();
  }
  manifest["control"] = {{"mean", {0.0}}, {"std", {1.0}}, {"label_speed_mps", {{"run", 3.0}}}, {"max_turn_rad", 1.0}};
  std::ofstream(dir / "manifest.json") << manifest.dump();
  try {
    load_native_generator(dir.string());
    FAIL() << "loaded a control of the wrong size";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("12 values"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace motion
