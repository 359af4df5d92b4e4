#pragma once
// The body parts retargeting matches between two skeletons, and the joint names each naming
// convention gives them (Mixamo, the Unreal mannequin, CMU mb and daz, Bandai-Namco).
#include <string>
#include <vector>

#include "model/data/skeleton.h"

namespace motion {

// In this order: where a joint has several matched joints below it, the first two fix its
// rest-pose alignment (retarget.h), so the spine and neck come before the limbs.
enum class Role {
  kHips, kSpine, kChest, kNeck, kHead,
  kLeftClavicle, kLeftUpperArm, kLeftForeArm, kLeftHand,
  kRightClavicle, kRightUpperArm, kRightForeArm, kRightHand,
  kLeftThigh, kLeftShin, kLeftFoot, kLeftToe,
  kRightThigh, kRightShin, kRightFoot, kRightToe,
};
inline constexpr int kRoleCount = 21;
const char* role_name(Role role);  // "left thigh", ...
// The names the tables look for, in the order they are tried ("mixamorig:" and any other
// namespace before a ':' is dropped from a joint's name first).
const std::vector<std::string>& role_joint_names(Role role);
// Each role's joint in `skeleton` (-1: none): the first of role_joint_names present.
std::vector<int> find_roles(const Skeleton& skeleton);

}  // namespace motion
