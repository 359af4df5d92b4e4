// The protocol end to end on the shipped model and evaluator: reproducible with a fixed seed.
#include "model/eval/evaluation.h"

#include <cmath>

#include <gtest/gtest.h>

#include "model/data/error.h"

namespace motion::eval {
namespace {

const char* kModel = MOTION_SOURCE_DIR "/models/default";

struct Fixture {
  FeatureNetwork net = FeatureNetwork::load(MOTION_SOURCE_DIR "/models/evaluator-daz");
  ProtocolConfig config = [] {
    ProtocolConfig c;
    c.replications = 2;
    c.samples = 24;
    c.diversity_pairs = 50;
    c.stride = 8;
    c.rollouts = 2;
    c.rollout_frames = 60;
    return c;
  }();
  RealReference ref = [this] {
    DatasetConfig data = read_model_record(kModel, MOTION_DATA_DIR "/cmu").data;
    return build_reference(net, data, config);
  }();
  std::unique_ptr<Generator> gen = load_generator(kModel, 1);
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

TEST(Evaluation, ReferenceUsesTheModelsTestTrials) {
  Fixture& f = fixture();
  EXPECT_GT(f.ref.test_windows.count(), 50);
  EXPECT_EQ(f.ref.test_features.count(), f.ref.test_windows.count());
  EXPECT_GT(f.ref.limits.real_mean_speed, 0.1);   // walking and running joints move
  EXPECT_LT(f.ref.limits.real_mean_speed, 10.0);
  EXPECT_GT(f.ref.limits.real_max_extent, 0.5);   // metres: a body is about a metre from hips to head
  EXPECT_LT(f.ref.limits.real_max_extent, 2.0);
}

TEST(Evaluation, ReproducibleWithAFixedSeed) {
  Fixture& f = fixture();
  const EvaluationResult a = evaluate_generator(*f.gen, StyleMode::kCurrent, 1.0f, f.net, f.ref, f.config, nullptr);
  const EvaluationResult b = evaluate_generator(*f.gen, StyleMode::kCurrent, 1.0f, f.net, f.ref, f.config, nullptr);
  ASSERT_EQ(a.fid_values.size(), 2u);
  EXPECT_EQ(a.fid_values, b.fid_values);
  EXPECT_EQ(a.diversity_values, b.diversity_values);
  EXPECT_EQ(a.kinematics.speed_w1.mean, b.kinematics.speed_w1.mean);
  EXPECT_EQ(a.stability.tail_speed_ratio, b.stability.tail_speed_ratio);
  for (double v : a.fid_values) EXPECT_TRUE(std::isfinite(v));
  ProtocolConfig other = f.config;
  other.seed = f.config.seed + 1;
  const EvaluationResult c = evaluate_generator(*f.gen, StyleMode::kCurrent, 1.0f, f.net, f.ref, other, nullptr);
  EXPECT_NE(a.fid_values, c.fid_values);
}

TEST(Evaluation, RealFloorIsReproducible) {
  Fixture& f = fixture();
  const auto a = real_floor(f.net, f.ref, f.config, nullptr);
  const auto b = real_floor(f.net, f.ref, f.config, nullptr);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].fid_values, b[0].fid_values);
  EXPECT_EQ(a[1].fid_values, b[1].fid_values);
  EXPECT_GT(a[1].diversity.mean, 0);
  const std::string md = markdown_table(a);
  EXPECT_NE(md.find("real: train vs test"), std::string::npos);
  EXPECT_NE(md.find("real: test vs test"), std::string::npos);
}

TEST(Evaluation, RejectsAnEvaluatorOfAnotherFps) {
  Fixture& f = fixture();
  DatasetConfig data = read_model_record(kModel, MOTION_DATA_DIR "/cmu").data;
  data.fps = 60;
  EXPECT_THROW(build_reference(f.net, data, f.config), InvalidArgument);
  EXPECT_THROW(read_model_record("/nonexistent/model", ""), NotFound);
}

}  // namespace
}  // namespace motion::eval
