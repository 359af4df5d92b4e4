#include "model/generate/rig_names.h"

#include <array>

namespace motion {
namespace {

struct RoleNames {
  const char* name;
  std::vector<std::string> joints;
};

// One row per role: daz, Unreal, CMU mb / Mixamo, Bandai-Namco spellings. Where conventions
// disagree on a name ("Spine" is Mixamo's lowest spine joint, mb's middle one) the more specific
// names come first, so each convention's chest is its top spine joint.
const std::array<RoleNames, kRoleCount>& table() {
  static const std::array<RoleNames, kRoleCount> t{{
      {"hips", {"hip", "pelvis", "Hips"}},
      {"spine", {"abdomen", "spine_01", "LowerBack", "Spine"}},
      {"chest", {"chest", "spine_05", "spine_03", "Spine2", "Chest", "Spine1"}},
      {"neck", {"neck", "neck_01", "Neck"}},
      {"head", {"head", "Head"}},
      {"left clavicle", {"lCollar", "clavicle_l", "LeftShoulder", "Shoulder_L"}},
      {"left upper arm", {"lShldr", "upperarm_l", "LeftArm", "UpperArm_L"}},
      {"left forearm", {"lForeArm", "lowerarm_l", "LeftForeArm", "LowerArm_L"}},
      {"left hand", {"lHand", "hand_l", "LeftHand", "Hand_L"}},
      {"right clavicle", {"rCollar", "clavicle_r", "RightShoulder", "Shoulder_R"}},
      {"right upper arm", {"rShldr", "upperarm_r", "RightArm", "UpperArm_R"}},
      {"right forearm", {"rForeArm", "lowerarm_r", "RightForeArm", "LowerArm_R"}},
      {"right hand", {"rHand", "hand_r", "RightHand", "Hand_R"}},
      {"left thigh", {"lThigh", "thigh_l", "LeftUpLeg", "UpperLeg_L"}},
      {"left shin", {"lShin", "calf_l", "LeftLeg", "LowerLeg_L"}},
      {"left foot", {"lFoot", "foot_l", "LeftFoot", "Foot_L"}},
      {"left toe", {"ball_l", "LeftToeBase", "Toes_L"}},
      {"right thigh", {"rThigh", "thigh_r", "RightUpLeg", "UpperLeg_R"}},
      {"right shin", {"rShin", "calf_r", "RightLeg", "LowerLeg_R"}},
      {"right foot", {"rFoot", "foot_r", "RightFoot", "Foot_R"}},
      {"right toe", {"ball_r", "RightToeBase", "Toes_R"}},
  }};
  return t;
}

std::string without_namespace(const std::string& name) {
  const size_t colon = name.rfind(':');
  return colon == std::string::npos ? name : name.substr(colon + 1);
}

}  // namespace

const char* role_name(Role role) { return table()[static_cast<int>(role)].name; }

const std::vector<std::string>& role_joint_names(Role role) { return table()[static_cast<int>(role)].joints; }

std::vector<int> find_roles(const Skeleton& skeleton) {
  std::vector<int> found(kRoleCount, -1);
  for (int r = 0; r < kRoleCount; ++r)
    for (const std::string& want : table()[r].joints) {
      for (size_t j = 0; j < skeleton.joints.size() && found[r] < 0; ++j)
        if (without_namespace(skeleton.joints[j].name) == want) found[r] = static_cast<int>(j);
      if (found[r] >= 0) break;
    }
  return found;
}

}  // namespace motion
