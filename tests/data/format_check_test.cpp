// The format checks of issue 9: the same CMU trials as ASF/AMC, mb BVH and daz BVH.
#include <gtest/gtest.h>

#include <set>

#include "model/data/asf_amc.h"
#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "test_util.h"

namespace motion {
namespace {

const char* kTrials[] = {"07_01", "07_02", "07_05", "07_09", "07_10", "07_11", "09_06"};

IndexRow row(const std::string& release, const std::string& trial) {
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv"))
    if (r.release == release && r.trial == trial) return r;
  throw NotFound(release + " " + trial);
}

Vec3 at(const std::vector<double>& p, size_t frame, size_t joints, int j) {
  const size_t i = (frame * joints + j) * 3;
  return {p[i], p[i + 1], p[i + 2]};
}

Vec3 unit(Vec3 a, Vec3 b) {
  Vec3 d{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (double& c : d) c /= n;
  return d;
}

double angle_deg(const Vec3& a, const Vec3& b) {
  const double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return std::acos(std::fmin(1.0, std::fmax(-1.0, d))) / kDegToRad;
}

double rotation_angle_deg(const Mat3& a, const Mat3& b) {
  const Mat3 r = mul(transpose(a), b);
  return std::acos(std::fmin(1.0, std::fmax(-1.0, (r[0] + r[4] + r[8] - 1) / 2))) / kDegToRad;
}

// (a) FK of an ASF/AMC trial equals FK of its own conversion to BVH read back.
TEST(FormatCheck, AmcEqualsItsBvhConversion) {
  for (const char* trial : kTrials) {
    const Motion amc = read_trial(test::kCmu, row("asfamc", trial));
    const Motion bvh = parse_bvh(write_bvh(amc), std::string(trial) + ".bvh", amc.skeleton.unit_metres);
    const double d = test::max_joint_distance(joint_positions(amc), joint_positions(bvh));
    EXPECT_LT(d, 1e-6) << trial;
    std::printf("(a) %s: %d frames, max joint distance %.2g m\n", trial, amc.frames, d);
  }
}

// (b) Against the independent cgspeed mb BVH of the same trial (same skeleton, renamed). The
// cgspeed conversion collapses the thorax and both wrist bones: the joints after them (Neck and
// the shoulders, the hand's FingerBase and Thumb) have zero offsets where the ASF has the bone's
// direction * length. So: the offsets agree except there, the rotations agree exactly (AMC posed
// on the mb offsets matches within 20 um), and with each file's own offsets every joint before a
// collapsed bone (legs, spine up to Spine1) agrees within 20 um.
TEST(FormatCheck, AmcMatchesMbBvh) {
  const std::set<std::string> collapsed = {"Neck", "LeftShoulder", "RightShoulder", "LeftFingerBase", "LThumb",
                                           "RightFingerBase", "RThumb"};
  for (const char* trial : kTrials) {
    const Motion amc = read_trial(test::kCmu, row("asfamc", trial));
    const Motion mb = read_trial(test::kCmu, row("mb", trial));  // rest frame dropped
    ASSERT_EQ(mb.frames, amc.frames) << trial;
    const size_t nj = mb.skeleton.joints.size();
    ASSERT_EQ(nj, amc.skeleton.joints.size());
    std::set<std::string> differ;
    std::vector<bool> after_collapse(nj);
    for (size_t j = 0; j < nj; ++j) {
      const Joint &a = amc.skeleton.joints[j], &b = mb.skeleton.joints[j];
      ASSERT_EQ(a.parent, b.parent) << b.name;
      double d = 0;
      for (int k = 0; k < 3; ++k) d = std::max(d, std::fabs(a.offset[k] - b.offset[k]));
      if (d > 1e-4) differ.insert(b.name);
      after_collapse[j] = collapsed.count(b.name) || (b.parent >= 0 && after_collapse[b.parent]);
    }
    EXPECT_EQ(differ, collapsed) << trial;
    Motion posed = amc;
    posed.skeleton = mb.skeleton;
    const double d_all = test::max_joint_distance(joint_positions(posed), joint_positions(mb));
    EXPECT_LT(d_all, 2e-5) << trial;  // 5.4e-6 m measured (print precision of the files)
    const auto pa = joint_positions(amc), pm = joint_positions(mb);
    double d_own = 0;
    for (size_t i = 0; i < pa.size(); i += 3)
      if (!after_collapse[(i / 3) % nj])
        d_own = std::max(d_own, test::max_joint_distance({pa[i], pa[i + 1], pa[i + 2]}, {pm[i], pm[i + 1], pm[i + 2]}));
    EXPECT_LT(d_own, 2e-5) << trial;
    std::printf("(b) %s: %d frames; on mb offsets max joint distance %.3g m; own offsets, joints before a collapsed bone %.3g m, all joints %.3g m\n",
                trial, amc.frames, d_all, d_own, test::max_joint_distance(pa, pm));
  }
}

// (c) Against the daz BVH (another rig, centimetres). Tolerances are the measured values rounded
// up (docs/DATA.md): root rotation 1e-4 deg (print precision), translation residual after the
// per-axis fit < 4 cm, leg direction error mean < 10 deg and max < 60 deg (the daz rig's hips and
// knees sit elsewhere, so the segment directions differ by a pose-dependent few degrees).
TEST(FormatCheck, AmcMatchesDazBvh) {
  double pooled[3][4] = {};  // n, sx, sy, sxx, sxy per axis, all trials together
  double pooled_xy[3] = {};
  for (const char* trial : kTrials) {
    const Motion amc = read_trial(test::kCmu, row("asfamc", trial));
    const Motion daz = read_trial(test::kCmu, row("daz", trial));
    ASSERT_EQ(daz.frames, amc.frames) << trial;
    const int n = amc.frames;
    // Root rotation frame by frame.
    double rot = 0;
    for (int f = 0; f < n; ++f)
      rot = std::max(rot, rotation_angle_deg(joint_rotation(amc.skeleton.joints[0], amc.frame(f)),
                                             joint_rotation(daz.skeleton.joints[0], daz.frame(f))));
    EXPECT_LT(rot, 2e-4) << trial;  // 9.1e-5 deg measured
    // Root translation: per-axis least-squares fit daz = scale * amc + shift (file units).
    double scale[3], resid[3];
    for (int k = 0; k < 3; ++k) {
      double sx = 0, sy = 0, sxx = 0, sxy = 0;
      for (int f = 0; f < n; ++f) {
        const double x = amc.frame(f)[k], y = daz.frame(f)[k];
        sx += x, sy += y, sxx += x * x, sxy += x * y;
      }
      pooled[k][0] += n, pooled[k][1] += sx, pooled[k][2] += sy, pooled[k][3] += sxx, pooled_xy[k] += sxy;
      scale[k] = (n * sxy - sx * sy) / (n * sxx - sx * sx);
      const double shift = (sy - scale[k] * sx) / n;
      resid[k] = 0;
      for (int f = 0; f < n; ++f) resid[k] = std::max(resid[k], std::fabs(daz.frame(f)[k] - scale[k] * amc.frame(f)[k] - shift));
      EXPECT_LT(resid[k], 4.0) << trial << " axis " << k;
    }
    EXPECT_NEAR(scale[2], 5.5, 0.15) << trial;  // z, the walking direction: well conditioned
    // Leg directions hip -> knee -> ankle, both legs.
    const auto pa = joint_positions(amc), pd = joint_positions(daz);
    const size_t ja = amc.skeleton.joints.size(), jd = daz.skeleton.joints.size();
    const std::pair<const char*, const char*> legs[][3] = {
        {{"lfemur", "lThigh"}, {"ltibia", "lShin"}, {"lfoot", "lFoot"}},
        {{"rfemur", "rThigh"}, {"rtibia", "rShin"}, {"rfoot", "rFoot"}}};
    double leg_max = 0, leg_sum = 0;
    int leg_n = 0;
    for (const auto& leg : legs) {
      for (int seg = 0; seg < 2; ++seg) {
        const int a0 = amc.skeleton.find(leg[seg].first), a1 = amc.skeleton.find(leg[seg + 1].first);
        const int d0 = daz.skeleton.find(leg[seg].second), d1 = daz.skeleton.find(leg[seg + 1].second);
        for (int f = 0; f < n; ++f) {
          const double e = angle_deg(unit(at(pa, f, ja, a0), at(pa, f, ja, a1)), unit(at(pd, f, jd, d0), at(pd, f, jd, d1)));
          leg_max = std::max(leg_max, e);
          leg_sum += e;
          ++leg_n;
        }
      }
    }
    EXPECT_LT(leg_sum / leg_n, 10) << trial;
    EXPECT_LT(leg_max, 60) << trial;
    std::printf("(c) %s: root rotation max %.2g deg; translation scale x %.4f y %.4f z %.4f, max residual %.3f %.3f %.3f cm; leg direction mean %.2f max %.2f deg\n",
                trial, rot, scale[0], scale[1], scale[2], resid[0], resid[1], resid[2], leg_sum / leg_n, leg_max);
  }
  double s[3];
  for (int k = 0; k < 3; ++k) {
    const double n = pooled[k][0], sx = pooled[k][1], sy = pooled[k][2], sxx = pooled[k][3];
    s[k] = (n * pooled_xy[k] - sx * sy) / (n * sxx - sx * sx);
  }
  std::printf("(c) all seven trials pooled: translation scale x %.4f y %.4f z %.4f daz units per ASF unit\n", s[0], s[1], s[2]);
  EXPECT_NEAR(s[2], 5.5, 0.15);
}

}  // namespace
}  // namespace motion
