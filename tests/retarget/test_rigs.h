#pragma once
// Test rigs built from the shipped model's skeleton (CMU daz): renamed into other conventions,
// legs scaled, arms lowered into an A-pose; and motion of the shipped model to put on them.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "model/data/bvh.h"
#include "model/data/rotation.h"
#include "model/generate/generator.h"
#include "model/generate/retarget.h"

namespace motion::test {

inline const std::string kModel = std::string(MOTION_SOURCE_DIR) + "/models/default";

// daz joint -> (CMU mb, Bandai-Namco) names, written out here rather than taken from the name
// tables under test.
inline const std::map<std::string, std::pair<std::string, std::string>> kRenames = {
    {"hip", {"Hips", "Hips"}},           {"abdomen", {"LowerBack", "Spine"}}, {"chest", {"Spine1", "Chest"}},
    {"neck", {"Neck", "Neck"}},          {"head", {"Head", "Head"}},
    {"lCollar", {"LeftShoulder", "Shoulder_L"}}, {"lShldr", {"LeftArm", "UpperArm_L"}},
    {"lForeArm", {"LeftForeArm", "LowerArm_L"}}, {"lHand", {"LeftHand", "Hand_L"}},
    {"rCollar", {"RightShoulder", "Shoulder_R"}}, {"rShldr", {"RightArm", "UpperArm_R"}},
    {"rForeArm", {"RightForeArm", "LowerArm_R"}}, {"rHand", {"RightHand", "Hand_R"}},
    {"lThigh", {"LeftUpLeg", "UpperLeg_L"}},   {"lShin", {"LeftLeg", "LowerLeg_L"}},
    {"lFoot", {"LeftFoot", "Foot_L"}},         {"rThigh", {"RightUpLeg", "UpperLeg_R"}},
    {"rShin", {"RightLeg", "LowerLeg_R"}},     {"rFoot", {"RightFoot", "Foot_R"}},
};
enum class Names { kMb, kBandai };

inline Skeleton model_skeleton() {
  RigSpec spec;
  spec.bvh_hierarchy = load_generator(kModel, 1)->info().bvh_hierarchy;
  return parse_rig(spec);
}

// Joints without a convention name keep their daz names.
inline Skeleton renamed(Skeleton sk, Names names) {
  for (Joint& j : sk.joints)
    if (auto it = kRenames.find(j.name); it != kRenames.end())
      j.name = names == Names::kMb ? it->second.first : it->second.second;
  return sk;
}

inline bool below(const Skeleton& sk, int j, int ancestor) {
  for (int p = sk.joints[j].parent; p >= 0; p = sk.joints[p].parent)
    if (p == ancestor) return true;
  return false;
}

// Thigh and shin bones (and the foot's End Site) times `factor`.
inline Skeleton legs_scaled(Skeleton sk, const std::string& left_thigh, const std::string& right_thigh, double factor) {
  for (const std::string& thigh : {left_thigh, right_thigh}) {
    const int t = sk.find(thigh);
    for (size_t j = 0; j < sk.joints.size(); ++j)
      if (below(sk, static_cast<int>(j), t)) {
        for (double& o : sk.joints[j].offset) o *= factor;
        for (double& o : sk.joints[j].end_site) o *= factor;
      }
  }
  return sk;
}

// Each arm below its upper-arm joint turned `degrees` down about the forward axis (z).
inline Skeleton a_pose(Skeleton sk, const std::string& left_arm, const std::string& right_arm, double degrees) {
  for (int side = 0; side < 2; ++side) {
    const int arm = sk.find(side == 0 ? left_arm : right_arm);
    const Mat3 r = axis_rotation(2, (side == 0 ? -degrees : degrees) * kDegToRad);
    for (size_t j = 0; j < sk.joints.size(); ++j)
      if (below(sk, static_cast<int>(j), arm)) {
        Joint& joint = sk.joints[j];
        const Vec3 o = apply(r, {joint.offset[0], joint.offset[1], joint.offset[2]});
        const Vec3 e = apply(r, {joint.end_site[0], joint.end_site[1], joint.end_site[2]});
        joint.offset = o;
        joint.end_site = e;
      }
  }
  return sk;
}

// `frames` frames of the shipped model's served motion from its first walk seed, as channels.
inline Motion model_motion(int frames) {
  const auto gen = load_generator(kModel, 1);
  const ModelInfo& info = gen->info();
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  for (size_t i = 0; i < info.seed_trials.size() && seed.trial.empty(); ++i)
    if (info.seed_trial_labels[i] == "walk") seed.trial = info.seed_trials[i];
  SessionState state = gen->start(seed, 7, 1.0f, info.default_style, OutputFormat::kChannels);
  Motion m;
  m.skeleton = model_skeleton();
  m.frame_time = 1 / info.fps;
  m.frames = frames;
  std::vector<float> v = gen->output(state);
  std::vector<std::vector<float>> out(1);
  for (int f = 0; f < frames; ++f) {
    if (f > 0) {
      gen->step({&state}, out);
      v = out[0];
    }
    m.values.insert(m.values.end(), v.begin(), v.end());
  }
  return m;
}

// The motion retargeted onto `rig`.
inline Motion retargeted(const Motion& source, const Skeleton& rig, const std::map<std::string, std::string>& map = {}) {
  Retarget r(source.skeleton, rig, map);
  Motion m;
  m.skeleton = rig;
  m.frame_time = source.frame_time;
  m.frames = source.frames;
  std::vector<double> frame;
  for (int f = 0; f < source.frames; ++f) {
    r.apply(source.frame(f), frame);
    m.values.insert(m.values.end(), frame.begin(), frame.end());
  }
  return m;
}

}  // namespace motion::test
