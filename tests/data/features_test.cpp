#include <gtest/gtest.h>

#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"
#include "test_util.h"

namespace motion {
namespace {

Motion mb_trial(const std::string& trial) {
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv"))
    if (r.release == "mb" && r.trial == trial) return read_trial(test::kCmu, r);
  throw NotFound(trial);
}

// Features -> motion starting from the original's first heading and position.
Motion invert(const FeatureLayout& layout, const FeatureClip& clip, const Motion& original) {
  const double* v0 = original.frame(0);
  const Joint& root = original.skeleton.joints[0];
  const Mat3 r = joint_rotation(root, v0);
  const Vec3 p = joint_translation(root, v0);
  return from_features(layout, clip, original.frame_time, std::atan2(r[2], r[8]), p[0], p[2]);
}

TEST(Features, LayoutNamesEveryChannel) {
  const Motion m = mb_trial("07_05");
  const FeatureLayout l = FeatureLayout::for_skeleton(m.skeleton);
  EXPECT_EQ(l.dim(), 7 + 30 * 3);
  EXPECT_EQ(l.names[FeatureLayout::kHeight], "Hips.height");
  EXPECT_EQ(l.names[FeatureLayout::kRootRotation], "Hips.Zrotation");
  EXPECT_EQ(l.names[FeatureLayout::kHeadingChange], "Hips.heading_change");
  EXPECT_EQ(l.names[FeatureLayout::kDisplacement + 1], "Hips.dz");
  EXPECT_EQ(l.names[FeatureLayout::kJointsBegin], "LHipJoint.Zrotation");
  EXPECT_EQ(l.joint_of.back(), 30);
}

TEST(Features, AreHeadingAndPositionInvariant) {
  // Turning and moving the whole motion leaves every feature unchanged.
  Motion m = mb_trial("07_05");
  const FeatureLayout l = FeatureLayout::for_skeleton(m.skeleton);
  const FeatureClip a = to_features(l, m);
  Motion turned = m;
  for (int f = 0; f < m.frames; ++f) {
    double* v = turned.frame(f);
    const Mat3 r = mul(axis_rotation(1, 1.0), joint_rotation(m.skeleton.joints[0], m.frame(f)));
    const Vec3 e = matrix_to_euler({2, 1, 0}, r, {v[3] * kDegToRad, v[4] * kDegToRad, v[5] * kDegToRad});
    const double c = std::cos(1.0), s = std::sin(1.0), x = v[0], z = v[2];
    v[0] = c * x + s * z + 30;
    v[2] = -s * x + c * z - 7;
    for (int k = 0; k < 3; ++k) v[3 + k] = e[k] / kDegToRad;
  }
  const FeatureClip b = to_features(l, turned);
  double worst = 0;
  for (size_t i = 0; i < a.values.size(); ++i) worst = std::max(worst, double(std::fabs(a.values[i] - b.values[i])));
  EXPECT_LT(worst, 1e-4);
}

TEST(Features, FirstFrameCarriesTheSecondFramesMotion) {
  const Motion m = mb_trial("07_05");
  const FeatureLayout l = FeatureLayout::for_skeleton(m.skeleton);
  const FeatureClip c = to_features(l, m);
  for (int d = FeatureLayout::kHeadingChange; d < FeatureLayout::kJointsBegin; ++d) EXPECT_EQ(c.frame(0)[d], c.frame(1)[d]);
  EXPECT_GT(std::fabs(c.frame(1)[FeatureLayout::kDisplacement + 1]), 0.1);  // walking forward
}

TEST(Features, AnglesAreUnwrapped) {
  Motion m = mb_trial("07_05");
  // Add a full turn to one joint's channel in the second half: features must not jump.
  const int ch = m.skeleton.channel_offset(m.skeleton.find("LeftArm"));
  for (int f = m.frames / 2; f < m.frames; ++f) m.frame(f)[ch] += 360;
  const FeatureLayout l = FeatureLayout::for_skeleton(m.skeleton);
  const FeatureClip c = to_features(l, m);
  const int d = FeatureLayout::kJointsBegin + 3 * (m.skeleton.find("LeftArm") - 1);
  for (int f = 1; f < c.frames; ++f) EXPECT_LT(std::fabs(c.frame(f)[d] - c.frame(f - 1)[d]), 0.5) << f;
}

TEST(Features, SixDLayoutHoldsTwoMatrixColumnsPerJoint) {
  const Motion m = mb_trial("07_05");
  const FeatureLayout l = FeatureLayout::for_skeleton(m.skeleton, RotationFormat::k6d);
  EXPECT_EQ(l.dim(), 7 + 30 * 6);
  EXPECT_EQ(l.names[FeatureLayout::kRootRotation], "Hips.Zrotation");  // the root's tilt stays Euler
  EXPECT_EQ(l.names[FeatureLayout::kJointsBegin], "LHipJoint.r00");
  EXPECT_EQ(l.names[FeatureLayout::kJointsBegin + 5], "LHipJoint.r21");
  EXPECT_EQ(l.joint_of.back(), 30);
  const FeatureClip c = to_features(l, m);
  for (int f = 0; f < c.frames; f += 10) {
    const float* x = c.frame(f) + FeatureLayout::kJointsBegin;
    for (int j = 0; j < 30; ++j, x += 6) {  // two orthonormal columns
      EXPECT_NEAR(x[0] * x[0] + x[1] * x[1] + x[2] * x[2], 1, 1e-5);
      EXPECT_NEAR(x[3] * x[3] + x[4] * x[4] + x[5] * x[5], 1, 1e-5);
      EXPECT_NEAR(x[0] * x[3] + x[1] * x[4] + x[2] * x[5], 0, 1e-5);
    }
  }
  EXPECT_THROW(parse_rotation_format("quaternion"), InvalidArgument);
}

TEST(Features, SixDColumnsAreOrthonormalisedOnTheWayBack) {
  // A model's output is not exactly orthonormal: scaling the first column and leaning the second
  // towards it must give the same pose; zero columns must still give a finite pose.
  const Motion m = mb_trial("07_05");
  const FeatureLayout l = FeatureLayout::for_skeleton(m.skeleton, RotationFormat::k6d);
  const FeatureClip c = to_features(l, m);
  FeatureClip bent = c, zero = c;
  for (int f = 0; f < c.frames; ++f) {
    float* x = bent.values.data() + static_cast<size_t>(f) * c.dim + FeatureLayout::kJointsBegin;
    for (int j = 0; j < 30; ++j, x += 6) {
      for (int k = 0; k < 3; ++k) x[3 + k] += 0.3f * x[k];
      for (int k = 0; k < 3; ++k) x[k] *= 2.5f;
    }
    float* z = zero.values.data() + static_cast<size_t>(f) * c.dim + FeatureLayout::kJointsBegin;
    std::fill(z, z + 30 * 6, 0.0f);
  }
  const double d = test::max_joint_distance(joint_positions(invert(l, c, m)), joint_positions(invert(l, bent, m)));
  EXPECT_LT(d, 1e-4);
  for (double v : joint_positions(invert(l, zero, m))) ASSERT_TRUE(std::isfinite(v));
}

// Every walk/run trial of every release: BVH/AMC -> features -> BVH within 1 um of FK (1.5e-7 m
// measured on 138 trials; the margin is float rounding on trials the data may add).
TEST(Features, RoundTripWithinOneMicrometreOnEveryWalkRunTrial) {
  int trials = 0;
  double worst = 0;
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv")) {
    if (r.label != "walk" && r.label != "run") continue;
    const Motion m = read_trial(test::kCmu, r);
    for (RotationFormat format : {RotationFormat::kEuler, RotationFormat::k6d}) {
      const FeatureLayout l = FeatureLayout::for_skeleton(m.skeleton, format);
      const Motion back = invert(l, to_features(l, m), m);
      const double d = test::max_joint_distance(joint_positions(m), joint_positions(back));
      EXPECT_LT(d, 1e-6) << r.file << (format == RotationFormat::k6d ? " (6d)" : " (euler)");
      worst = std::max(worst, d);
    }
    ++trials;
  }
  EXPECT_EQ(trials, test::raw_index_count(5, "walk") + test::raw_index_count(5, "run"));
  std::printf("features round trip: %d walk/run trials, worst joint error %.3g m\n", trials, worst);
}

TEST(Resample, PhasesAreSourceFramesAt120To30) {
  const Motion m = mb_trial("07_05");
  ASSERT_EQ(resample_phases(m, 30), 4);
  for (int p = 0; p < 4; ++p) {
    const Motion r = resample(m, 30, p);
    EXPECT_EQ(r.frames, (m.frames - 1 - p) / 4 + 1);
    EXPECT_NEAR(r.frame_time, 1.0 / 30, 1e-12);
    for (int k = 0; k < r.frames; k += 17)
      for (int c = 0; c < m.skeleton.channel_count(); ++c) ASSERT_EQ(r.frame(k)[c], m.frame(p + 4 * k)[c]);
  }
}

TEST(Resample, SlerpsBetweenFrames) {
  // 120 -> 80 fps puts every other output frame halfway between two source frames.
  Motion m = mb_trial("07_05");
  m.frame_time = 1.0 / 120;  // the file says .0083333; exact 120 fps puts frame 1 at source 1.5
  const Motion r = resample(m, 80, 0);
  EXPECT_EQ(resample_phases(m, 80), 1);
  EXPECT_EQ(r.frames, static_cast<int>((m.frames - 1) / 1.5) + 1);
  const auto pr = joint_positions(r.skeleton, r.frame(1));  // source position 1.5
  const auto a = joint_positions(m.skeleton, m.frame(1)), b = joint_positions(m.skeleton, m.frame(2));
  std::vector<double> mid(a.size());
  for (size_t i = 0; i < a.size(); ++i) mid[i] = (a[i] + b[i]) / 2;
  EXPECT_LT(test::max_joint_distance(pr, mid), 2e-3);  // slerp vs averaged positions: close, not equal
  // The rotations themselves are the slerp midpoints.
  const int j = m.skeleton.find("LeftUpLeg"), o = m.skeleton.channel_offset(j);
  auto quat = [&](const double* v) {
    return matrix_to_quat(joint_rotation(m.skeleton.joints[j], v + o));
  };
  const Quat want = slerp(quat(m.frame(1)), quat(m.frame(2)), 0.5), got = quat(r.frame(1));
  const double dot = std::fabs(want[0] * got[0] + want[1] * got[1] + want[2] * got[2] + want[3] * got[3]);
  EXPECT_NEAR(dot, 1.0, 1e-12);
  EXPECT_THROW(resample(m, 0, 0), InvalidArgument);
}

TEST(Mirror, ReflectsJointPositionsAndSwapsSides) {
  const Motion m = mb_trial("07_05");
  const Motion mm = mirror(m);
  const std::vector<int> pair = mirror_pairs(m.skeleton);
  EXPECT_EQ(pair[m.skeleton.find("LeftUpLeg")], m.skeleton.find("RightUpLeg"));
  EXPECT_EQ(pair[m.skeleton.find("LHipJoint")], m.skeleton.find("RHipJoint"));
  EXPECT_EQ(pair[m.skeleton.find("LThumb")], m.skeleton.find("RThumb"));
  EXPECT_EQ(pair[m.skeleton.find("LowerBack")], m.skeleton.find("LowerBack"));
  for (int f = 0; f < m.frames; f += 50) {
    const auto a = joint_positions(m.skeleton, m.frame(f)), b = joint_positions(mm.skeleton, mm.frame(f));
    for (size_t j = 0; j < pair.size(); ++j) {
      EXPECT_NEAR(b[j * 3], -a[pair[j] * 3], 1e-9);
      EXPECT_NEAR(b[j * 3 + 1], a[pair[j] * 3 + 1], 1e-9);
      EXPECT_NEAR(b[j * 3 + 2], a[pair[j] * 3 + 2], 1e-9);
    }
  }
  // daz pairs lCollar/rCollar and leftEye/rightEye.
  const Motion daz = read_bvh(test::kCmu + "/daz/07/07_05.bvh", 0.01);
  const auto dp = mirror_pairs(daz.skeleton);
  EXPECT_EQ(dp[daz.skeleton.find("lCollar")], daz.skeleton.find("rCollar"));
  EXPECT_EQ(dp[daz.skeleton.find("leftEye")], daz.skeleton.find("rightEye"));
  EXPECT_NO_THROW(mirror(daz));
}

TEST(Normalizer, FloorsStdAndKeepsConstants) {
  FeatureClip c;
  c.dim = 3;
  c.frames = 4;
  c.values = {0, 5, 1, 2, 5, 1.001f, 4, 5, 1, 6, 5, 1.002f};
  const Normalizer z = Normalizer::fit({c}, 0.05f);
  EXPECT_FLOAT_EQ(z.mean[0], 3);
  EXPECT_NEAR(z.std[0], std::sqrt(5.0), 1e-5);
  EXPECT_TRUE(z.constant[1]);
  EXPECT_FALSE(z.constant[2]);
  EXPECT_FLOAT_EQ(z.std[2], 0.05f);  // floored
  std::vector<float> v = c.values;
  z.normalize(v);
  EXPECT_FLOAT_EQ(v[1], 0);
  z.denormalize(v);
  for (size_t i = 0; i < v.size(); ++i) EXPECT_NEAR(v[i], c.values[i], 1e-5);
  std::vector<float> bad(4);
  EXPECT_THROW(z.normalize(bad), InvalidArgument);
}

}  // namespace
}  // namespace motion
