// A control model's session (model.control): steered by default along its own heading at its seed
// label's median speed, its target read by the network, its manifest's control checked at load.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/generate/steering.h"
#include "model/runtime/native_generator.h"
#include "native_fixtures.h"

namespace motion {
namespace {

const std::string& control_model() {
  static const std::string dir = testing::tiny_model("adain", "transition", true, true);
  return dir;
}

using testing::distance;
using testing::step_all;

nlohmann::json read_manifest(const std::filesystem::path& dir) {
  std::ifstream in(dir / "manifest.json");
  return nlohmann::json::parse(in);
}

double label_speed(const std::string& label) {
  return read_manifest(control_model()).at("control").at("label_speed_mps").at(label).get<double>();
}

// A session from frame 5 of the model's first seed trial, rng 1, noise 0.
SessionState noiseless_session(const Generator& g) {
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = g.info().seed_trials.front();
  seed.frame = 5;
  return g.start(seed, 1, 0.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
}

TEST(ControlInput, ASessionKeepsItsHeadingAtItsLabelsSpeedAndReadsItsTarget) {
  const auto g = load_native_generator(control_model());
  SessionState s = noiseless_session(*g);
  EXPECT_EQ(s.control.heading, s.heading);
  // CMU "mb" runs (tiny_config): the median root speed of the training runs.
  EXPECT_GT(s.control.speed, 1.5);
  EXPECT_LT(s.control.speed, 6.0);
  EXPECT_DOUBLE_EQ(s.control.speed, label_speed("run"));
  // The same state but turned towards its left: another next pose (noise 0: nothing else differs).
  SessionState turned = s;
  turned.control.heading += M_PI / 2;
  std::vector<SessionState> states = {s, turned};
  std::vector<std::vector<float>> out;
  step_all(*g, states, out);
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
  std::vector<SessionState> from = {g->start(at, 1, 0.0f, StyleMode::kCurrent, OutputFormat::kChannels)};
  const std::vector<float> first = g->output(from[0]);
  pose.previous_pose.assign(first.begin(), first.end());
  std::vector<std::vector<float>> out;
  step_all(*g, from, out);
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
  EXPECT_DOUBLE_EQ(still.control.speed, label_speed("run"));
}

// A control model with two motion styles (model.motion_styles). CMU takes have no style, so every
// training frame reads zeros; the network still reads a session's one-hot.
const std::string& styled_model() {
  static const std::string dir = [] {
    const std::filesystem::path d = test::temp_path("control_input_styles");
    TrainConfig c = testing::tiny_config();
    c.model.posterior = Posterior::kTransition;
    c.model.decoder_state = true;
    c.model.control = true;
    c.model.motion_styles = {"brisk", "weary"};
    c.steps = 3;
    Trainer(c, Dataset::load(c.data)).run(d.string(), nullptr);
    return d.string();
  }();
  return dir;
}

TEST(ControlInput, EachCharacterDrawsAMotionStyleTheNetworkReadsAndAClientCanSet) {
  const auto g = load_native_generator(styled_model());
  ASSERT_TRUE(g->info().control);
  const ControlRange& range = *g->info().control;
  EXPECT_EQ(range.motion_styles, (std::vector<std::string>{"brisk", "weary"}));
  EXPECT_EQ(read_manifest(styled_model()).at("control").at("styles"), nlohmann::json({"brisk", "weary"}));
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = g->info().seed_trials.front();
  seed.frame = 4;
  std::set<int> drawn;
  for (uint64_t rng = 1; rng <= 16; ++rng)
    drawn.insert(g->start(seed, rng, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures).control.style);
  EXPECT_EQ(drawn, (std::set<int>{0, 1})) << "sixteen characters should not all draw one of two styles";

  SessionState brisk = g->start(seed, 1, 0.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  ControlRequest ask;
  ask.motion_style = "weary";
  check_control(range, ask, "control");
  SessionState weary = brisk;
  apply_control(range, ask, weary.control);
  EXPECT_EQ(weary.control.style, 1);
  brisk.control.style = 0;
  std::vector<SessionState> states = {brisk, weary};
  std::vector<std::vector<float>> out;
  step_all(*g, states, out);
  EXPECT_GT(distance(out[0], out[1]), 1e-5) << "the network does not read the motion style";

  ask.motion_style = "jaunty";
  try {
    check_control(range, ask, "set_control.control");
    FAIL() << "an unknown motion style was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("set_control.control.motion_style: 'jaunty' is not a motion style of the "
                                         "model (brisk, weary)"),
              std::string::npos)
        << e.what();
  }
}

// A path (Control.path): the target faces each waypoint in turn at its speed, drops the ones
// within reach, and keeps the last heading and speed once all are reached; a session's step
// steers by it from where its root is.
TEST(ControlInput, APathFacesEachWaypointInTurnAndKeepsTheLastHeading) {
  ControlTarget t{0.3, 1.0, 0};
  t.path = {{0, 5, 1.2}, {5, 5, 0}};
  follow_path(t, 0, 0);
  EXPECT_DOUBLE_EQ(t.heading, 0);  // +z ahead
  EXPECT_DOUBLE_EQ(t.speed, 1.2);
  ASSERT_EQ(t.path.size(), 2u);
  follow_path(t, 0, 4.6);  // 0.4 m from the first: on to the second, at the speed it had
  ASSERT_EQ(t.path.size(), 1u);
  EXPECT_NEAR(t.heading, std::atan2(5, 0.4), 1e-12);
  EXPECT_DOUBLE_EQ(t.speed, 1.2);
  const double last = t.heading;
  follow_path(t, 4.7, 5.1);
  EXPECT_TRUE(t.path.empty());
  EXPECT_DOUBLE_EQ(t.heading, last);

  const auto g = load_native_generator(control_model());
  SessionState s = noiseless_session(*g);
  const double unit = g->info().unit_metres, x = s.position[0] * unit, z = s.position[1] * unit;
  ControlRequest left;
  left.path = {{x + 4, z, 0}};  // 4 m along +x: a quarter turn to the left of +z
  apply_control(*g->info().control, left, s.control);
  std::vector<SessionState> states = {s};
  std::vector<std::vector<float>> out;
  step_all(*g, states, out);
  EXPECT_NEAR(states[0].control.heading, M_PI / 2, 1e-9);
  ControlRequest heading;
  heading.heading = 0;
  apply_control(*g->info().control, heading, states[0].control);
  EXPECT_TRUE(states[0].control.path.empty()) << "a heading clears the path";

  // Refused by name: too many points, a point at infinity, a speed out of the range.
  ControlRequest bad;
  bad.path.assign(kMaxWaypoints + 1, Waypoint{1, 1, 0});
  const auto refused = [&](const ControlRequest& r) {
    try {
      check_control(*g->info().control, r, "c");
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused(bad).find("c.path: 257 waypoints, at most 256"), std::string::npos) << refused(bad);
  bad.path = {{1, 1, 0}, {INFINITY, 0, 0}};
  EXPECT_NE(refused(bad).find("c.path[1]: the point must be finite"), std::string::npos) << refused(bad);
  bad.path = {{1, 1, 1000}};
  EXPECT_NE(refused(bad).find("c.path[0].speed_mps: 1000 is outside the model's range"), std::string::npos)
      << refused(bad);
}

TEST(ControlInput, AManifestWithoutItsControlIsRefusedByName) {
  const std::filesystem::path dir = test::temp_path("control_input_no_control");
  std::filesystem::remove_all(dir);
  std::filesystem::copy(control_model(), dir);
  nlohmann::json manifest = read_manifest(dir);
  // Writes the manifest and expects loading it to fail with `why` in its message.
  auto expect_refused = [&](const std::string& why) {
    std::ofstream(dir / "manifest.json") << manifest.dump();
    try {
      load_native_generator(dir.string());
      FAIL() << "loaded a manifest that should fail with '" << why << "'";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  manifest.erase("control");
  expect_refused("no control");
  manifest["control"] = {{"mean", {0.0}}, {"std", {1.0}}, {"label_speed_mps", {{"run", 3.0}}}, {"max_turn_rad", 1.0}, {"speed_range_mps", {0.5, 3.0}}};
  expect_refused("12 values");
  manifest["control"] = read_manifest(control_model()).at("control");
  manifest["control"]["speed_range_mps"] = {2.0, 1.0};
  expect_refused("speed_range_mps must be [min, max]");
  manifest["control"] = read_manifest(control_model()).at("control");
  manifest["control"]["styles"] = {"brisk"};
  expect_refused("control.styles differ from config.model.motion_styles");
}

}  // namespace
}  // namespace motion
