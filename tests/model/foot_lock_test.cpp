// Foot locking with two-bone IK (model/generate/foot_lock.h) on a two-legged test rig: a foot
// that slides low and slowly is locked on the ground with the leg bent to keep it there, lets go
// when the body has walked on, never jumps, and a foot in the air is left alone.
#include <gtest/gtest.h>

#include <cmath>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/generate/foot_lock.h"
#include "model/generate/motion_filters.h"

namespace motion {
namespace {

// Centimetres; legs of 45 + 45 cm, a 15 cm foot pointing forward (+z), y up.
std::string leg(const std::string& side, double x) {
  return "  JOINT " + side + "UpLeg\n  {\n    OFFSET " + std::to_string(x) +
         " 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT " + side +
         "Leg\n    {\n      OFFSET 0 -45 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      JOINT " + side +
         "Foot\n      {\n        OFFSET 0 -45 0\n        CHANNELS 3 Zrotation Xrotation Yrotation\n        JOINT " +
         side + "ToeBase\n        {\n          OFFSET 0 -8 12\n          CHANNELS 3 Zrotation Xrotation Yrotation\n"
         "          End Site\n          {\n            OFFSET 0 0 3\n          }\n        }\n      }\n    }\n  }\n";
}

Skeleton rig() {
  const std::string text = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
                           "Zrotation Xrotation Yrotation\n" + leg("Left", 10) + leg("Right", -10) +
                           "}\nMOTION\nFrames: 0\nFrame Time: 0.0333333\n";
  return parse_bvh(text, "rig", 0.01).skeleton;
}

// Channels of a frame: hips at (0, height, z), both knees bent by `knee` degrees (the hip
// flexed to keep the shin vertical-ish), the right foot lifted by a bent right leg.
std::vector<double> frame(const Skeleton& sk, double z, double height, double knee, double right_lift) {
  std::vector<double> v(sk.channel_count(), 0.0);
  v[1] = height;
  v[2] = z;
  auto set = [&](const std::string& joint, double x_degrees) { v[sk.channel_offset(sk.find(joint)) + 1] = x_degrees; };
  set("LeftUpLeg", -knee / 2);
  set("LeftLeg", knee);
  set("LeftFoot", -knee / 2);
  set("RightUpLeg", -right_lift);
  set("RightLeg", 2 * right_lift);
  set("RightFoot", -right_lift);
  return v;
}

Vec3 world(const Skeleton& sk, const std::vector<double>& channels, const std::string& joint, Mat3* rotation = nullptr) {
  std::vector<Mat3> rot;
  std::vector<Vec3> pos;
  forward_kinematics(sk, channels.data(), rot, pos);
  if (rotation) *rotation = rot[sk.find(joint)];
  return pos[sk.find(joint)];
}

double distance(const Vec3& a, const Vec3& b) { return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]); }

struct Rig {
  Skeleton sk = rig();
  // Planted: the ankle 8 cm up, the toe and its End Site on the floor.
  FootGround ground{{std::vector<std::string>{"LeftFoot", "LeftToeBase", "LeftToeBase.end"},
                     std::vector<std::string>{"RightFoot", "RightToeBase", "RightToeBase.end"}},
                    {std::vector<double>{8, 0, 0}, std::vector<double>{8, 0, 0}}};
  FilterConfig config = [] {
    FilterConfig c;
    c.foot_lock_halflife = 0.05;
    return c;
  }();
  FootLock lock{sk, 1, ground, config, 30};
  FootState feet;
};

// The animated left toe slides forward at 0.3 m/s, 2 cm above the ground, knee bent 40 degrees.
TEST(FootLock, ASlowLowFootIsLockedOnTheGroundAndTheLegBendsToKeepIt) {
  Rig r;
  const double height = 45 * std::cos(20 * kDegToRad) * 2 + 8 + 2;  // toe 2 cm up
  Vec3 locked{};
  double worst_step = 0;
  for (int t = 0; t < 20; ++t) {
    std::vector<double> v = frame(r.sk, t * 1.0, height, 40, 30);
    Mat3 animated_foot;
    world(r.sk, v, "LeftFoot", &animated_foot);
    r.lock.apply(v, r.feet);
    const Vec3 toe = world(r.sk, v, "LeftToeBase");
    if (t == 12) locked = toe;
    if (t > 12) worst_step = std::max(worst_step, distance(toe, locked));
    Mat3 foot;
    world(r.sk, v, "LeftFoot", &foot);
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(foot[i], animated_foot[i], 1e-9) << "the foot keeps its orientation";
  }
  EXPECT_TRUE(r.feet.feet[0].locked);
  EXPECT_FALSE(r.feet.feet[1].contact) << "the right foot is in the air";
  EXPECT_LT(worst_step, 0.05) << "the locked toe stays within half a millimetre (cm units)";
  EXPECT_NEAR(locked[1], 0.0, 0.1) << "on the ground, not 2 cm above it";
}

TEST(FootLock, TheLockLetsGoWhenTheBodyWalksOnWithoutAJump) {
  Rig r;
  const double height = 45 * std::cos(20 * kDegToRad) * 2 + 8 + 1;
  Vec3 previous{};
  double largest_step = 0;
  bool released = false;
  for (int t = 0; t < 90; ++t) {
    std::vector<double> v = frame(r.sk, t * 1.0, height, 40, 30);  // 0.3 m/s: the lock falls behind
    const Vec3 animated = world(r.sk, v, "LeftToeBase");
    r.lock.apply(v, r.feet);
    const Vec3 toe = world(r.sk, v, "LeftToeBase");
    if (t > 0) largest_step = std::max(largest_step, distance(toe, previous));
    previous = toe;
    if (t > 30 && !r.feet.feet[0].locked) released = true;
    if (t == 89) {
      const Vec3 lowered{animated[0], animated[1] - r.feet.drop, animated[2]};  // the body came down 1 cm
      EXPECT_NEAR(r.feet.drop, 1.0, 0.05);
      EXPECT_LT(distance(toe, lowered), 0.1) << "back on the animation after letting go";
    }
  }
  EXPECT_TRUE(released) << "20 cm behind the animated toe, the lock lets go";
  // Unblended, the toe would jump the 20 cm in one frame. The inertializer's fastest catch-up is
  // 20 cm x (2 ln 2 / halflife) / e per second = 6.8 cm a frame at 30 fps, plus the animation's 1.
  EXPECT_LT(largest_step, 8.0);
}

TEST(FootLock, AFootInTheAirIsLeftAlone) {
  Rig r;
  const double height = 45 * std::cos(20 * kDegToRad) * 2 + 8;  // left toe on the ground
  const Skeleton& sk = r.sk;
  const int right_hip = sk.channel_offset(sk.find("RightUpLeg"));
  for (int t = 0; t < 30; ++t) {
    std::vector<double> v = frame(sk, 0, height, 40, 30), before = v;  // right toe 12 cm up
    r.lock.apply(v, r.feet);
    for (int i = right_hip; i < right_hip + 12; ++i) EXPECT_NEAR(v[i], before[i], 1e-9) << "right leg channel " << i;
  }
  EXPECT_TRUE(r.feet.feet[0].contact);
  EXPECT_FALSE(r.feet.feet[1].contact);
}

// A body whose lowest toe stays 4 cm up (the model's hover) is lowered onto the ground, smoothly.
TEST(FootLock, AFloatingBodyIsLoweredOntoTheGroundWithoutAJump) {
  Rig r;
  const double height = 45 * std::cos(20 * kDegToRad) * 2 + 8 + 4;
  double previous = height, largest_change = 0, toe = 0;
  for (int t = 0; t < 60; ++t) {
    std::vector<double> v = frame(r.sk, 0, height, 40, 30);
    r.lock.apply(v, r.feet);
    largest_change = std::max(largest_change, std::abs(v[1] - previous));
    previous = v[1];
    toe = world(r.sk, v, "LeftToeBase")[1];
  }
  EXPECT_NEAR(toe, 0.0, 0.05) << "the lowest toe on the ground after 2 s";
  EXPECT_LT(largest_change, 0.5) << "the hips come down less than 5 mm a frame (4 cm over 0.3 s)";
}

TEST(FootLock, ARigItCannotLockIsRefusedByName) {
  Rig r;
  FootGround other = r.ground;
  other.points[1][1] = "RightToe";
  try {
    FootLock(r.sk, 1, other, r.config, 30);
    FAIL() << "a ground for other joints must be refused";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("RightToe"), std::string::npos) << e.what();
  }
  Skeleton footless = r.sk;
  footless.joints[footless.find("LeftFoot")].name = "LeftAnkle";
  EXPECT_THROW(foot_points(footless), InvalidArgument);
  FilterConfig bad;
  bad.contact_height = 0;
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

}  // namespace
}  // namespace motion
