// Retargeting (model/generate/retarget.h) of the shipped model's motion onto rigs built from its
// skeleton: renamed only it moves exactly like the model; in an A-pose rest its joints land where
// the T-pose rig's do; on a Mixamo rig and on rigs with 0.8x and 1.2x legs, the independent
// evaluation v2 metrics (model/eval) stay inside the shipped bars (models/bars.toml) against the
// model's own motion.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>


#include "model/data/kinematics.h"
#include "model/eval/bars.h"
#include "model/eval/motion_metrics.h"
#include "tests/retarget/test_rigs.h"

namespace motion::test {
namespace {

const Motion& source() {
  static const Motion m = model_motion(900);  // 30 s at 30 fps
  return m;
}

double max_position_gap(const Motion& a, const Motion& b, const std::vector<std::pair<int, int>>& joints) {
  double worst = 0;
  for (int f = 0; f < a.frames; ++f) {
    const std::vector<double> pa = joint_positions(a.skeleton, a.frame(f)), pb = joint_positions(b.skeleton, b.frame(f));
    for (const auto& [ja, jb] : joints)
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(pa[3 * ja + k] - pb[3 * jb + k]));
  }
  return worst;  // metres
}

std::vector<std::pair<int, int>> every_joint(const Skeleton& sk) {
  std::vector<std::pair<int, int>> j;
  for (size_t i = 0; i < sk.joints.size(); ++i) j.push_back({static_cast<int>(i), static_cast<int>(i)});
  return j;
}

TEST(Retarget, ARigRenamedOnlyMovesExactlyLikeTheModel) {
  // Body parts under Mixamo names (the tables match them), the rest under new names and the map.
  Skeleton rig = source().skeleton;
  std::map<std::string, std::string> map;
  const std::map<std::string, std::string> mixamo = {
      {"hip", "Hips"}, {"abdomen", "Spine"}, {"chest", "Spine2"}, {"neck", "Neck"}, {"head", "Head"},
      {"lThigh", "LeftUpLeg"}, {"lShin", "LeftLeg"}, {"lFoot", "LeftFoot"}, {"rThigh", "RightUpLeg"},
      {"rShin", "RightLeg"}, {"rFoot", "RightFoot"}, {"lShldr", "LeftArm"}, {"rHand", "RightHand"}};
  for (Joint& j : rig.joints) {
    const auto it = mixamo.find(j.name);
    const std::string name = "mixamorig:" + (it != mixamo.end() ? it->second : "X_" + j.name);
    if (it == mixamo.end()) map[name] = j.name;
    j.name = name;
  }
  const Motion out = retargeted(source(), rig, map);
  const double gap = max_position_gap(source(), out, every_joint(rig));
  EXPECT_LT(gap, 1e-6);  // metres: 1e-4 cm
  RecordProperty("max_position_gap_m", std::to_string(gap));
  double worst_channel = 0;
  for (size_t i = 0; i < out.values.size(); ++i) {
    const double d = std::remainder(out.values[i] - source().values[i], 360.0);
    worst_channel = std::max(worst_channel, std::abs(d));
  }
  EXPECT_LT(worst_channel, 1e-4);  // degrees, and centimetres for the root's translation
  RecordProperty("max_channel_gap", std::to_string(worst_channel));
}

TEST(Retarget, AnAPoseRigMovesLikeTheTPoseRig) {
  const Skeleton t_rig = legs_scaled(renamed(source().skeleton, Names::kBandai), "UpperLeg_L", "UpperLeg_R", 0.8);
  const Skeleton a_rig = a_pose(t_rig, "UpperArm_L", "UpperArm_R", 45);
  const Motion t = retargeted(source(), t_rig), a = retargeted(source(), a_rig);
  const double gap = max_position_gap(t, a, every_joint(t_rig));
  EXPECT_LT(gap, 0.01);
  // The rest poses differ by far more: the correction is doing the work.
  EXPECT_GT(max_position_gap(Motion{t_rig, 1, 1, std::vector<double>(t_rig.channel_count())},
                             Motion{a_rig, 1, 1, std::vector<double>(a_rig.channel_count())}, every_joint(t_rig)),
            0.1);
  RecordProperty("max_gap_m", std::to_string(gap));
}

// The metrics an engine sees, each foot point's ground found as evaluation v2 finds it in real
// motion (a low percentile of its height, here over the motion itself: a rig has no real data).
struct Measured {
  eval::MotionMetrics metrics;
  double ankle_ground = 0;  // m, the ankles' mean ground: how high a planted ankle stands
};
Measured measure(const Motion& m) {
  Motion named = m;
  for (Joint& j : named.skeleton.joints) j.name = j.name.substr(j.name.rfind(':') + 1);  // mixamorig:
  const eval::BodyTrack track = eval::body_track(named);
  const eval::BodyPoints points = eval::body_points_for(named.skeleton);
  const eval::Ground ground = eval::estimate_ground({track}, points);
  return {eval::measure(track, points, ground, {}),
          (ground.height[points.foot[0][0]] + ground.height[points.foot[1][0]]) / 2};
}

struct BarCase {
  std::string rig;
  double scale;  // lengths of the rig over the model's
  Measured measured;
};

TEST(Retarget, FeetAndSmoothnessStayInsideTheBarsOnThreeRigs) {
  const Skeleton mixamo = parse_rig(RigSpec{"", "mixamo", {}});
  const Skeleton short_legs = a_pose(legs_scaled(renamed(source().skeleton, Names::kBandai), "UpperLeg_L", "UpperLeg_R", 0.8),
                                     "UpperArm_L", "UpperArm_R", 40);
  const Skeleton long_legs = legs_scaled(renamed(source().skeleton, Names::kMb), "LeftUpLeg", "RightUpLeg", 1.2);
  const Measured reference = measure(source());
  std::vector<BarCase> cases;
  for (const auto& [name, rig] : {std::pair{"mixamo", mixamo}, {"0.8x legs", short_legs}, {"1.2x legs", long_legs}})
  {
    const double scale = Retarget(source().skeleton, rig, {}).leg_scale();
    cases.push_back({name, scale, measure(retargeted(source(), rig))});
  }
  const eval::Bars bars = eval::read_bars(std::string(MOTION_SOURCE_DIR) + "/models/bars.toml");
  const std::map<std::string, bool> lengths = {
      {"hover_m", true}, {"contact_fraction", false}, {"skating_low_mps", true}, {"jerk_mps3", true}};
  int checked = 0;
  for (const eval::Bar& bar : bars.bars) {
    const auto length = lengths.find(bar.metric);
    if (length == lengths.end() || bar.raw || bar.alone) continue;
    const double ref = reference.metrics.scalars.at(bar.metric);
    for (const BarCase& c : cases) {
      // Against the model's motion as the reference; lengths compared at the rig's size.
      const double ratio = c.measured.metrics.scalars.at(bar.metric) / (length->second ? c.scale : 1) / ref;
      SCOPED_TRACE(c.rig + ", " + bar.name + ": ratio " + std::to_string(ratio));
      if (bar.test == eval::BarTest::kRatioBetween) {
        EXPECT_GE(ratio, bar.value);
        EXPECT_LE(ratio, bar.max);
      } else {
        ASSERT_EQ(bar.test, eval::BarTest::kMaxRatio);
        EXPECT_LE(ratio, bar.value);
      }
      RecordProperty(c.rig + " " + bar.metric, std::to_string(c.measured.metrics.scalars.at(bar.metric)) + " (model " +
                                                   std::to_string(ref) + ", ratio " + std::to_string(ratio) + ")");
      ++checked;
    }
  }
  EXPECT_EQ(checked, 12);  // hover, contact, skating and jerk on three rigs
  // Neither floating nor sinking: each rig's planted ankles stand as high as the model's, scaled.
  for (const BarCase& c : cases) {
    EXPECT_NEAR(c.measured.ankle_ground, c.scale * reference.ankle_ground, 0.01) << c.rig;
    RecordProperty(c.rig + " ankle_ground_m", std::to_string(c.measured.ankle_ground) + " (model " +
                                                  std::to_string(reference.ankle_ground) + " x " + std::to_string(c.scale) + ")");
  }
}

TEST(Retarget, NameTablesMatchTheUnrealMannequinAndScaleTheRootByLegLength) {
  Skeleton rig = legs_scaled(source().skeleton, "lThigh", "rThigh", 1.2);
  const std::map<std::string, std::string> unreal = {
      {"hip", "pelvis"}, {"abdomen", "spine_01"}, {"chest", "spine_03"}, {"lThigh", "thigh_l"}, {"lShin", "calf_l"},
      {"lFoot", "foot_l"}, {"rThigh", "thigh_r"}, {"rShin", "calf_r"}, {"rFoot", "foot_r"}, {"lHand", "hand_l"}};
  for (Joint& j : rig.joints)
    if (auto it = unreal.find(j.name); it != unreal.end()) j.name = it->second;
  Retarget r(source().skeleton, rig, {});
  std::map<std::string, std::string> matched;
  for (const JointMatch& m : r.matches()) matched[m.rig_joint] = m.model_joint;
  for (const auto& [daz, name] : unreal) EXPECT_EQ(matched[name], daz) << name;
  EXPECT_NEAR(r.leg_scale(), 1.2, 1e-9);
  std::vector<double> out;
  r.apply(source().frame(100), out);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(out[k], 1.2 * source().frame(100)[k], 1e-9);
}

}  // namespace
}  // namespace motion::test
