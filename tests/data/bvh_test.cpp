#include <gtest/gtest.h>

#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "test_util.h"

namespace motion {
namespace {

TEST(Bvh, ParsesHierarchyChannelsAndFloatSyntax) {
  const Motion m = parse_bvh(test::kTinyBvh, "tiny.bvh", 0.01);
  ASSERT_EQ(m.skeleton.joints.size(), 3u);
  EXPECT_EQ(m.skeleton.joints[1].name, "LeftLeg");
  EXPECT_EQ(m.skeleton.joints[1].parent, 0);
  EXPECT_EQ(m.skeleton.joints[2].parent, 0);
  EXPECT_TRUE(m.skeleton.joints[1].has_end_site);
  EXPECT_DOUBLE_EQ(m.skeleton.joints[1].end_site[1], -2);
  EXPECT_EQ(m.skeleton.joints[1].channels[1], Channel::kXrotation);
  EXPECT_EQ(m.skeleton.channel_count(), 12);
  EXPECT_EQ(m.skeleton.channel_offset(2), 9);
  EXPECT_EQ(m.skeleton.find("RightLeg"), 2);
  EXPECT_EQ(m.skeleton.find("Nope"), -1);
  EXPECT_EQ(m.skeleton.channel_names()[3], "Hips.Zrotation");
  EXPECT_EQ(m.frames, 2);
  EXPECT_DOUBLE_EQ(m.frame_time, 0.0083333);
  EXPECT_DOUBLE_EQ(m.frame(1)[0], 1.5);
  EXPECT_DOUBLE_EQ(m.frame(1)[1], 10);
  EXPECT_DOUBLE_EQ(m.frame(1)[2], -0.25);
  EXPECT_DOUBLE_EQ(m.frame(1)[3], 4.59838e-15);
}

TEST(Bvh, AnyHierarchyAndChannelLayout) {
  // CRLF line ends, a root without position channels, a joint with no channels, a joint with
  // only position channels, no End Site, several values per line separated by tabs.
  const std::string text =
      "HIERARCHY\r\nROOT r\r\n{\r\n OFFSET 0 1 0\r\n CHANNELS 1 Yrotation\r\n"
      " JOINT fixed\r\n {\r\n  OFFSET 2 0 0\r\n  CHANNELS 0\r\n"
      "  JOINT slider\r\n  {\r\n   OFFSET 0 0 5\r\n   CHANNELS 2 Zposition Xposition\r\n  }\r\n }\r\n}\r\n"
      "MOTION\r\nFrames: 1\r\nFrame Time: 0.5\r\n90\t3\t4\r\n";
  const Motion m = parse_bvh(text, "any.bvh", 1.0);
  ASSERT_EQ(m.skeleton.joints.size(), 3u);
  EXPECT_EQ(m.skeleton.channel_count(), 3);
  EXPECT_FALSE(m.skeleton.joints[2].has_end_site);
  // Root at its offset (0, 1, 0) yawed 90 deg: fixed's (2, 0, 0) -> (0, 0, -2). slider's
  // position channels replace its offset's z and x: (4, 0, 3) -> (3, 0, -4) after the yaw.
  const auto p = joint_positions(m.skeleton, m.frame(0));
  EXPECT_NEAR(p[1], 1, 1e-12);
  EXPECT_NEAR(p[3], 0, 1e-12);
  EXPECT_NEAR(p[5], -2, 1e-12);
  EXPECT_NEAR(p[6], 3, 1e-12);
  EXPECT_NEAR(p[7], 1, 1e-12);
  EXPECT_NEAR(p[8], -2 - 4, 1e-12);
  // It writes and reads back unchanged.
  const Motion back = parse_bvh(write_bvh(m), "any2.bvh", 1.0);
  EXPECT_TRUE(same_layout(m.skeleton, back.skeleton));
  EXPECT_EQ(back.values, m.values);
}

TEST(Bvh, WriteThenReadGivesSameSkeletonAndValues) {
  const Motion m = read_bvh(test::kCmu + "/daz/07/07_05.bvh", 0.01);
  for (int precision : {9, 17}) {
    const Motion back = parse_bvh(write_bvh(m, precision), "roundtrip.bvh", 0.01);
    ASSERT_TRUE(same_layout(m.skeleton, back.skeleton));
    for (size_t j = 0; j < m.skeleton.joints.size(); ++j) {
      EXPECT_EQ(m.skeleton.joints[j].offset, back.skeleton.joints[j].offset);
      EXPECT_EQ(m.skeleton.joints[j].has_end_site, back.skeleton.joints[j].has_end_site);
    }
    ASSERT_EQ(back.frames, m.frames);
    EXPECT_EQ(back.frame_time, m.frame_time);
    // Relative error of a value printed with p significant digits is at most 5 * 10^-p.
    const double tol = 5 * std::pow(10.0, -precision);
    double worst = 0;
    for (size_t i = 0; i < m.values.size(); ++i)
      worst = std::max(worst, std::fabs(m.values[i] - back.values[i]) / std::max(std::fabs(m.values[i]), 1e-300));
    EXPECT_LE(worst, tol) << "precision " << precision;
  }
  // 17 digits is exact for doubles.
  EXPECT_EQ(parse_bvh(write_bvh(m, 17), "rt.bvh", 0.01).values, m.values);
}

TEST(Bvh, ReadsTheThreeDialects) {
  const Motion mb = read_bvh(test::kCmu + "/mb/07/07_05.bvh", release_unit_metres("mb"));
  EXPECT_EQ(mb.skeleton.joints.size(), 31u);
  EXPECT_EQ(mb.skeleton.channel_count(), 96);
  EXPECT_EQ(mb.skeleton.joints[1].channels[0], Channel::kZrotation);
  EXPECT_EQ(mb.skeleton.joints[1].channels[1], Channel::kYrotation);
  EXPECT_NEAR(mb.fps(), 120, 0.01);
  const Motion daz = read_bvh(test::kCmu + "/daz/07/07_05.bvh", release_unit_metres("daz"));
  EXPECT_EQ(daz.skeleton.joints.size(), 43u);
  EXPECT_EQ(daz.skeleton.channel_count(), 132);
  EXPECT_EQ(daz.skeleton.joints[1].channels[1], Channel::kXrotation);
  const Motion other = read_bvh(test::kCmu + "/other/16/16_01.bvh", release_unit_metres("other"));
  EXPECT_NEAR(other.fps(), 30, 0.01);
  EXPECT_EQ(other.skeleton.joints[1].name, "lhipjoint");
}

TEST(Kinematics, ForwardKinematicsOfKnownPose) {
  const Motion m = parse_bvh(test::kTinyBvh, "tiny.bvh", 0.01);
  // Frame 0: root at (0, 10, 0) unrotated; LeftLeg rotated 90 deg about z turns its end site
  // (0, -2, 0) to (2, 0, 0), but joint positions are the joints' own origins.
  const std::vector<double> p0 = joint_positions(m.skeleton, m.frame(0));
  ASSERT_EQ(p0.size(), 9u);
  EXPECT_NEAR(p0[1], 0.10, 1e-12);
  EXPECT_NEAR(p0[3], 0.01, 1e-12);
  EXPECT_NEAR(p0[4], 0.10, 1e-12);
  // Frame 1: root yawed 90 deg about y: the left leg offset (1, 0, 0) maps to (0, 0, -1).
  const std::vector<double> all = joint_positions(m);
  ASSERT_EQ(all.size(), 18u);
  EXPECT_NEAR(all[9 + 3], 0.015, 1e-9);
  EXPECT_NEAR(all[9 + 5], -0.0025 - 0.01, 1e-9);
  EXPECT_NEAR(all[9 + 6], 0.015, 1e-9);
  EXPECT_NEAR(all[9 + 8], -0.0025 + 0.01, 1e-9);
}

TEST(Kinematics, MetresUseTheSkeletonUnit) {
  const Motion cm = read_bvh(test::kCmu + "/mb/07/07_05.bvh", 0.01);
  const Motion asf = read_bvh(test::kCmu + "/mb/07/07_05.bvh", release_unit_metres("mb"));
  const auto a = joint_positions(cm.skeleton, cm.frame(1));
  const auto b = joint_positions(asf.skeleton, asf.frame(1));
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(b[i], a[i] * 5.644444 , 1e-5);
  // An adult's head joint (skull base) is 1.1 - 1.7 m above the ankle (with cm it would be 0.22).
  const int head = asf.skeleton.find("Head"), foot = asf.skeleton.find("LeftFoot");
  EXPECT_GT(b[head * 3 + 1] - b[foot * 3 + 1], 1.1);
  EXPECT_LT(b[head * 3 + 1] - b[foot * 3 + 1], 1.7);
}

}  // namespace
}  // namespace motion
