// The shipped models: models/default (the freeze/explode bar on a few test seeds, no NaN/Inf over
// 10,000 frames in either style mode, BVH output the reader reads back) and models/bandai (its
// licence and its noise).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "model/data/bvh.h"
#include "model/generate/generator.h"
#include "model/generate/model_spec.h"
#include "model/generate/rollout_check.h"
#include "tests/temp_path.h"

namespace motion {
namespace {

namespace fs = std::filesystem;

const std::string kModel = std::string(MOTION_SOURCE_DIR) + "/models/default";

// The bar on a few test seeds: 1,000 frames each (the speed of the last 1,000 frames is
// the whole rollout's), the model's default style (RolloutOptions::style unset).
RolloutOptions few_seed_rollouts() {
  RolloutOptions o;
  o.frames = 1000;
  o.tail = 1000;
  o.max_seeds = 3;
  return o;
}

TEST(ShippedModel, DoesNotFreezeOnTestSeeds) {
  const RolloutReport report = check_rollouts(kModel, few_seed_rollouts());
  ASSERT_EQ(report.results.size(), 3u);
  for (const auto& r : report.results)
    EXPECT_FALSE(r.frozen) << r.trial << ": speed " << r.tail_speed << " m/s";
}

TEST(ShippedModel, DoesNotExplodeOnTestSeeds) {
  const RolloutReport report = check_rollouts(kModel, few_seed_rollouts());
  ASSERT_EQ(report.results.size(), 3u);
  EXPECT_GT(report.real_speed, 0.1);
  // Normalised real features have unit variance: their mean magnitude is below 1 but not near 0.
  EXPECT_GT(report.real_drift, 0.4);
  EXPECT_LT(report.real_drift, 1.0);
  // The test clips walk and run roughly straight at human speeds.
  EXPECT_GT(report.real_root_speed, 0.3);
  EXPECT_LT(report.real_root_speed, 5.0);
  EXPECT_LT(report.real_turn_rate, 30.0);
  EXPECT_GT(report.real_root_height_min, 0.5);  // the hips of a standing adult, in metres
  EXPECT_LT(report.real_root_height_max, 1.2);
  // Real feet are on the ground: the lowest joint is a toe (mb) or an ankle (daz, whose feet end
  // in End Sites), 0-15 cm above it.
  EXPECT_GT(report.real_foot_height, -0.05);
  EXPECT_LT(report.real_foot_height, 0.15);
  for (const char* label : {"walk", "run"}) EXPECT_GT(report.real_label_speed.at(label), 0.1) << label;
  for (const auto& r : report.results) {
    EXPECT_TRUE(r.finite) << r.trial;
    EXPECT_GT(r.tail_speed, 0.1 * report.real_label_speed.at(r.label)) << r.trial;  // it still moves
    EXPECT_TRUE(std::isfinite(r.tail_drift) && r.tail_drift > 0) << r.trial;
    EXPECT_TRUE(std::isfinite(r.tail_turn_rate) && r.tail_root_speed > 0) << r.trial;
    // It travels like the test clips instead of turning on the spot (the mb model's early
    // stages, docs/HISTORY.md: 120-210).
    EXPECT_LT(r.tail_turn_rate, 30.0) << r.trial << ": turns on the spot";
    // Its hips stay at the height the real clips' legs reach (the mb model before its
    // root height was an output random-walked it: 1.11-1.36 m against at most 1.06).
    EXPECT_GE(r.tail_root_height, report.real_root_height_min) << r.trial;
    EXPECT_LE(r.tail_root_height, report.real_root_height_max) << r.trial << ": floats";
    EXPECT_FALSE(r.exploded) << r.trial << ": " << r.worst_channel << " outside by " << r.worst_excess;
  }
}

TEST(ShippedModel, TenThousandFramesStayFiniteInBothStyleModes) {
  for (StyleMode style : {StyleMode::kOnes, StyleMode::kCurrent}) {
    RolloutOptions o;
    o.frames = 10000;
    o.max_seeds = 2;
    o.style = style;
    const RolloutReport report = check_rollouts(kModel, o);
    ASSERT_EQ(report.results.size(), 2u);
    for (const auto& r : report.results)
      EXPECT_TRUE(r.finite) << r.trial << (style == StyleMode::kOnes ? " ones" : " current");
  }
}

// Trained on CMU's daz release: commercial use allowed. Its manifest's data_sources were added
// by hand after training; they are what make_manifest writes today.
TEST(ShippedModel, ListsItsCmuDataSource) {
  const ModelSpec spec = read_model_spec(kModel);
  ASSERT_EQ(spec.data_sources.size(), 1u);
  EXPECT_EQ(spec.data_sources[0].release, "daz");
  EXPECT_EQ(spec.data_sources[0].dataset, "CMU Graphics Lab Motion Capture Database");
  EXPECT_TRUE(commercial_use(spec.data_sources));
  nlohmann::json recorded;
  record_data_sources(recorded, {data_source("daz")});
  EXPECT_EQ(spec.manifest.at("data_sources"), recorded.at("data_sources"));
  EXPECT_EQ(spec.manifest.at("commercial_use"), recorded.at("commercial_use"));
  EXPECT_EQ(load_generator(kModel, 1)->info().data_sources.size(), 1u);
}

// The second shipped model (models/bandai) is trained on Bandai-Namco's locomotion set: non-commercial
// (CC BY-NC 4.0) in its manifest and in what its generator lists, and its recipe's correlated
// latent noise is in its manifest (docs/MODEL.md "Lever 10").
TEST(ShippedModel, TheBandaiModelIsNonCommercialAndDrawsItsRecipesNoise) {
  const std::string dir = std::string(MOTION_SOURCE_DIR) + "/models/bandai";
  const ModelSpec spec = read_model_spec(dir);
  nlohmann::json recorded;
  record_data_sources(recorded, {data_source("bandai")});
  EXPECT_EQ(spec.manifest.at("data_sources"), recorded.at("data_sources"));
  EXPECT_EQ(spec.manifest.at("commercial_use"), false);
  EXPECT_FALSE(commercial_use(load_generator(dir, 1)->info().data_sources));
  EXPECT_EQ(spec.train.noise_halflife, read_train_config(std::string(MOTION_SOURCE_DIR) + "/models/bandai.toml").noise_halflife);
  EXPECT_GT(spec.train.noise_halflife, 0);
}

TEST(ShippedModel, MotionGenerateWritesReadableBvh) {
  const fs::path out = test::temp_path("shipped_generate");
  fs::remove_all(out);
  const std::string tool = std::string(MOTION_BINARY_DIR) + "/model/tools/motion-generate";
  const std::string command = tool + " --model " + kModel + " --count 2 --frames 40 --out " +
                              out.string() + " --preview " + (out / "p.png").string() + " > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const auto generator = load_generator(kModel, 1);
  for (const char* name : {"gen_000.bvh", "gen_001.bvh"}) {
    const Motion m = read_bvh((out / name).string());
    EXPECT_EQ(m.frames, 40);
    EXPECT_EQ(m.skeleton.channel_names(), generator->info().channel_names);
    EXPECT_NEAR(m.frame_time, 1.0 / generator->info().fps, 1e-6);
  }
  EXPECT_GT(fs::file_size(out / "p.png"), 100u);
}

}  // namespace
}  // namespace motion
