// The control signal (model/data/control.h): the real root's next second read from a clip, and the
// desired one a steered session asks for, in the same layout and the same signs.
#include <gtest/gtest.h>

#include <cmath>

#include "model/data/control.h"
#include "model/data/dataset.h"

namespace motion {
namespace {

constexpr double kFps = 30, kUnit = 0.01;  // centimetre file units

// A clip whose root moves `step` file units forward per frame and turns `turn` radians per frame.
FeatureClip path_clip(int frames, double step, double turn) {
  FeatureClip c;
  c.dim = FeatureLayout::kJointsBegin;
  c.frames = frames;
  c.values.assign(static_cast<size_t>(frames) * c.dim, 0.0f);
  for (int f = 0; f < frames; ++f) {
    c.values[f * c.dim + FeatureLayout::kHeadingChange] = static_cast<float>(turn);
    c.values[f * c.dim + FeatureLayout::kDisplacement + 1] = static_cast<float>(step);
  }
  return c;
}

TEST(Control, AStraightWalkReadsItsDistanceAheadAndNoTurn) {
  const FeatureClip walk = path_clip(90, 4.5, 0);  // 1.35 m/s
  const std::vector<float> c = control_features(walk, kFps, kUnit);
  ASSERT_EQ(c.size(), 90u * kControlSize);
  for (int t : {0, 45, 89})  // the last frames read past the clip's end: the walk goes on
    for (int h = 0; h < kControlHorizons; ++h) {
      const float* v = &c[t * kControlSize + 4 * h];
      EXPECT_NEAR(v[0], 1.35 * kControlHorizonSeconds[h], 1e-4) << t << " " << h;
      EXPECT_NEAR(v[1], 0, 1e-5);
      EXPECT_NEAR(v[2], 0, 1e-6);
      EXPECT_NEAR(v[3], 1, 1e-6);
    }
}

TEST(Control, ATurnReadsItsFacingAndCurvesTowardsIt) {
  const double turn = 0.02;  // 34 deg/s
  const std::vector<float> c = control_features(path_clip(60, 4.5, turn), kFps, kUnit);
  const float* one_second = &c[10 * kControlSize + 8];
  EXPECT_NEAR(std::atan2(one_second[2], one_second[3]), 30 * turn, 1e-5);
  EXPECT_GT(one_second[1], 0.05);  // the path bends to the side it turns to
  const std::vector<float> other = control_features(path_clip(60, 4.5, -turn), kFps, kUnit);
  EXPECT_NEAR(other[10 * kControlSize + 9], -one_second[1], 1e-5);
}

TEST(Control, TheDesiredFutureOfAStraightWalkIsTheRealOne) {
  float desired[kControlSize];
  desired_control(0.3, 1.35, {0.3, 1.35}, 0.5, M_PI, desired);
  const std::vector<float> real = control_features(path_clip(90, 4.5, 0), kFps, kUnit);
  for (int i = 0; i < kControlSize; ++i) EXPECT_NEAR(desired[i], real[i], 1e-4) << i;
}

TEST(Control, ADesiredTurnTurnsTheShortWayAndASpeedChangeIsFollowed) {
  float left[kControlSize], right[kControlSize], faster[kControlSize], back[kControlSize];
  desired_control(0, 1.3, {M_PI / 2, 1.3}, 0.5, M_PI, left);
  desired_control(0, 1.3, {-M_PI / 2 + 4 * M_PI, 1.3}, 0.5, M_PI, right);  // the same as -90 degrees
  desired_control(0, 1.3, {0, 3.0}, 0.5, M_PI, faster);
  desired_control(0, 1.3, {M_PI * 0.999, 1.3}, 0.5, M_PI / 3, back);
  const float* l = left + 8;
  const float* r = right + 8;
  // After 1 s a half-life-0.5 s approach has covered 76% of the turn.
  EXPECT_NEAR(std::atan2(l[2], l[3]), 0.764 * M_PI / 2, 0.01);
  EXPECT_NEAR(std::atan2(r[2], r[3]), -0.764 * M_PI / 2, 0.01);
  EXPECT_GT(l[1], 0.1);
  EXPECT_LT(r[1], -0.1);
  EXPECT_GT(faster[8], 1.3 * 1.5);  // further ahead after 1 s than at the old speed
  EXPECT_LT(faster[8], 3.0);
  // A U-turn asks for no more than the data's largest turn within the last horizon.
  EXPECT_NEAR(std::atan2(back[10], back[11]), M_PI / 3, 1e-3);
}

// model.motion_styles: a take's style as a one-hot after the 12 values; a take of another style
// reads zeros (a style not given).
TEST(Control, ATakesStyleFollowsItsControlAsAOneHot) {
  Dataset ds;
  ds.config.fps = kFps;
  ds.layout.skeleton.unit_metres = kUnit;
  ControlStats stats;
  stats.normalizer.mean.assign(kControlSize, 0.0f);
  stats.normalizer.std.assign(kControlSize, 1.0f);
  stats.normalizer.constant.assign(kControlSize, false);
  stats.styles = {"elderly", "youthful"};
  FeatureClip clip = path_clip(20, 4.5, 0);
  clip.style = "youthful";
  const std::vector<float> c = normalized_controls(clip, ds, stats);
  ASSERT_EQ(c.size(), 20u * (kControlSize + 2));
  const std::vector<float> plain = control_features(clip, kFps, kUnit);
  for (int f = 0; f < 20; ++f) {
    for (int i = 0; i < kControlSize; ++i) EXPECT_FLOAT_EQ(c[f * 14 + i], plain[f * kControlSize + i]);
    EXPECT_EQ(c[f * 14 + kControlSize], 0.0f);
    EXPECT_EQ(c[f * 14 + kControlSize + 1], 1.0f);
  }
  clip.style = "proud";
  const std::vector<float> other = normalized_controls(clip, ds, stats);
  EXPECT_EQ(other[kControlSize], 0.0f);
  EXPECT_EQ(other[kControlSize + 1], 0.0f);
}

}  // namespace
}  // namespace motion
