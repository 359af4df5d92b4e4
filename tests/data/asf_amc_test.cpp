#include <gtest/gtest.h>

#include "model/data/asf_amc.h"
#include "model/data/kinematics.h"
#include "model/data/text_scan.h"
#include "test_util.h"

namespace motion {
namespace {

TEST(Asf, ReadsUnitsRootBonedataAndHierarchy) {
  const std::string path = test::kCmu + "/asfamc/07/07.asf";
  const Asf asf = parse_asf(read_file(path), path);
  EXPECT_DOUBLE_EQ(asf.length_unit, 0.45);
  EXPECT_NEAR(asf.unit_metres(), 0.056444, 1e-6);
  EXPECT_TRUE(asf.degrees);
  EXPECT_EQ(asf.root_order, (std::vector<std::string>{"TX", "TY", "TZ", "RX", "RY", "RZ"}));
  ASSERT_EQ(asf.bones.size(), 30u);
  const AsfBone& femur = asf.bones[1];
  EXPECT_EQ(femur.id, 2);
  EXPECT_EQ(femur.name, "lfemur");
  EXPECT_NEAR(femur.direction[1], -0.939693, 1e-6);
  EXPECT_DOUBLE_EQ(femur.length, 6.92462);
  EXPECT_DOUBLE_EQ(femur.axis[2], 20);
  EXPECT_EQ(femur.axis_order, "XYZ");
  EXPECT_EQ(femur.dofs, (std::vector<std::string>{"rx", "ry", "rz"}));
  ASSERT_EQ(femur.limits.size(), 3u);
  EXPECT_DOUBLE_EQ(femur.limits[0].first, -160);
  EXPECT_DOUBLE_EQ(femur.limits[2].second, 70);
  EXPECT_EQ(asf.bones[femur.parent].name, "lhipjoint");
  EXPECT_EQ(asf.bones[0].parent, -1);
  EXPECT_EQ(asf.order.size(), 30u);
}

TEST(Asf, SkeletonOffsetsComeFromDirectionTimesLength) {
  const std::string dir = test::kCmu + "/asfamc/07/";
  const Asf asf = parse_asf(read_file(dir + "07.asf"), "07.asf");
  const Skeleton sk = asf_skeleton(asf);
  ASSERT_EQ(sk.joints.size(), 31u);
  EXPECT_EQ(sk.joints[0].name, "root");
  EXPECT_EQ(sk.channel_count(), 96);
  const AsfBone& hip = asf.bones[0];
  const Joint& femur = sk.joints[sk.find("lfemur")];
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(femur.offset[k], hip.direction[k] * hip.length);
  EXPECT_TRUE(sk.joints[sk.find("ltoes")].has_end_site);
  EXPECT_FALSE(sk.joints[sk.find("ltibia")].has_end_site);
}

TEST(Amc, AxisFramesFoldIntoLocalRotations) {
  // One bone with axis (0, 0, 90) and a 30 degree rx: in the world it turns about the bone's
  // local x, which the axis frame maps to world y.
  const std::string asf =
      ":units\n length 1\n angle deg\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n position 0 0 0\n orientation 0 0 0\n"
      ":bonedata\n begin\n id 1\n name a\n direction 0 0 1\n length 1\n axis 0 0 90 XYZ\n dof rx\n end\n"
      " begin\n id 2\n name b\n direction 0 0 1\n length 1\n axis 0 0 0 XYZ\n end\n"
      ":hierarchy\n begin\n root a\n a b\n end\n";
  const Motion m = parse_asf_amc(asf, "t.asf", ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\na 30\n", "t.amc");
  const auto p = joint_positions(m);
  const int b = m.skeleton.find("b");
  // b sits at the end of a: (0, 0, 1) turned 30 degrees about world y -> (sin 30, 0, cos 30) metres * 0.0254.
  EXPECT_NEAR(p[b * 3 + 0], 0.5 * 0.0254, 1e-12);
  EXPECT_NEAR(p[b * 3 + 1], 0.0, 1e-12);
  EXPECT_NEAR(p[b * 3 + 2], std::sqrt(0.75) * 0.0254, 1e-12);
}

TEST(Amc, RootValuesAreTheMbRootValues) {
  // The mb BVH's root translation equals the AMC root values (data/README.md).
  const Motion m = read_asf_amc(test::kCmu + "/asfamc/07/07.asf", test::kCmu + "/asfamc/07/07_05.amc");
  EXPECT_EQ(m.frames, 517);
  EXPECT_DOUBLE_EQ(m.frame(0)[0], 7.46593);
  EXPECT_DOUBLE_EQ(m.frame(0)[1], 15.9937);
  EXPECT_NEAR(m.frame(0)[3], -3.66776, 1e-9);  // Zrotation = AMC rz
  EXPECT_NEAR(m.frame(0)[5], 7.11356, 1e-9);   // Xrotation = AMC rx
}

}  // namespace
}  // namespace motion
