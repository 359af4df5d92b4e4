#include "model/eval/kinematic_checks.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "model/data/error.h"

namespace motion::eval {
namespace {

// Two joints: a root moving along x at `speed` m/s at height 1, and a foot at height `foot_y`
// sliding with it. 30 fps.
PositionClip sliding(int frames, double speed, double foot_y) {
  PositionClip c{"t", "walk", frames, 2, {}};
  for (int f = 0; f < frames; ++f) {
    const float x = static_cast<float>(speed * f / 30.0);
    c.values.insert(c.values.end(), {x, 1.0f, 0.0f, x, float(foot_y), 0.1f});
  }
  return c;
}

TEST(KinematicChecks, ConstantVelocityHasThatSpeedAndNoAcceleration) {
  const MotionSamples s = motion_samples({sliding(10, 1.5, 0)}, 30, FootJoints{{1}, 1});
  ASSERT_EQ(s.speed.size(), 2u);
  ASSERT_EQ(s.speed[0].size(), 9u);
  ASSERT_EQ(s.acceleration[0].size(), 8u);
  for (float v : s.speed[0]) EXPECT_NEAR(v, 1.5, 1e-4);
  for (float a : s.acceleration[1]) EXPECT_NEAR(a, 0, 1e-2);
  EXPECT_EQ(s.foot_height.size(), 10u);
}

TEST(KinematicChecks, WassersteinOfAShiftIsTheShift) {
  std::vector<float> a, b;
  for (int i = 0; i < 100; ++i) {
    a.push_back(i * 0.1f);
    b.push_back(i * 0.1f + 2);
  }
  EXPECT_NEAR(wasserstein1(a, b), 2.0, 1e-5);
  EXPECT_NEAR(wasserstein1(a, a), 0.0, 1e-9);
  // Different sizes: {0, 1} vs {0, 0, 1, 1, 1}: quantile functions differ on [2/5, 1/2), by 1.
  EXPECT_NEAR(wasserstein1({0, 1}, {0, 0, 1, 1, 1}), 0.1, 1e-9);
}

TEST(KinematicChecks, DistanceOfIdenticalMotionIsZero) {
  const MotionSamples s = motion_samples({sliding(20, 1.0, 0)}, 30, FootJoints{{1}, 1});
  const MotionSamples t = motion_samples({sliding(20, 2.0, 0)}, 30, FootJoints{{1}, 1});
  EXPECT_NEAR(distribution_distance(s, s).speed, 0, 1e-9);
  EXPECT_NEAR(distribution_distance(t, s).speed, 1.0, 1e-4);
  EXPECT_NEAR(distribution_distance(t, s).mean_speed, 2.0, 1e-4);
}

TEST(KinematicChecks, SkatingIsFootSpeedOnlyWhileInContact) {
  const FootJoints feet{{1}, 1};
  const Skating on_floor = foot_skating({sliding(30, 0.8, 0.01)}, 30, feet, 0.0, 0.05);
  EXPECT_NEAR(on_floor.contact_speed, 0.8, 1e-4);
  EXPECT_NEAR(on_floor.contact_fraction, 1.0, 1e-9);
  const Skating lifted = foot_skating({sliding(30, 0.8, 0.3)}, 30, feet, 0.0, 0.05);
  EXPECT_EQ(lifted.contact_fraction, 0);
  EXPECT_EQ(lifted.contact_speed, 0);
}

TEST(KinematicChecks, FloorIsALowPercentileOfFootHeights) {
  MotionSamples s;
  for (int i = 0; i < 1000; ++i) s.foot_height.push_back(i * 0.001f);
  EXPECT_NEAR(floor_height(s), 0.019, 0.0015);
  EXPECT_THROW(floor_height(MotionSamples{}), InvalidArgument);
}

TEST(KinematicChecks, StabilityFlagsNanFreezingAndExplosion) {
  StabilityLimits limits;
  limits.real_mean_speed = 1.0;
  limits.real_max_extent = 1.0;
  limits.tail_frames = 10;
  {
    StabilityTracker t(limits, 2, 30);  // moving at 1.5 m/s, extent 0.9 m: healthy
    for (int f = 0; f < 50; ++f) {
      const float x = f * 0.05f;
      const float pose[6] = {x, 1, 0, x, 0.1f, 0};
      t.add(pose);
    }
    const auto r = t.result();
    EXPECT_FALSE(r.non_finite || r.exploded || r.frozen);
    EXPECT_NEAR(r.tail_speed, 1.5, 1e-3);
  }
  {
    StabilityTracker t(limits, 2, 30);  // stands still, then a joint flies off, then NaN
    const float still[6] = {0, 1, 0, 0, 0.1f, 0};
    for (int f = 0; f < 20; ++f) t.add(still);
    const float far[6] = {0, 1, 0, 5, 1, 0};
    t.add(far);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float bad[6] = {nan, 1, 0, 0, 0, 0};
    t.add(bad);
    const auto r = t.result();
    EXPECT_TRUE(r.exploded);
    EXPECT_EQ(r.first_explosion, 20);
    EXPECT_TRUE(r.non_finite);
    EXPECT_EQ(r.first_non_finite, 21);
  }
  {
    StabilityTracker t(limits, 2, 30);
    const float still[6] = {0, 1, 0, 0, 0.1f, 0};
    for (int f = 0; f < 20; ++f) t.add(still);
    EXPECT_TRUE(t.result().frozen);
  }
}

TEST(KinematicChecks, RejectsBadFeet) {
  EXPECT_THROW(motion_samples({sliding(5, 1, 0)}, 30, FootJoints{{7}, 1}), InvalidArgument);
}

}  // namespace
}  // namespace motion::eval
