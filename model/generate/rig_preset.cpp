// The rig presets of retarget.h.
#include <fmt/format.h>

#include "model/data/bvh.h"
#include "model/generate/retarget.h"

namespace motion {
namespace {

struct Bone {
  const char* name;
  const char* parent;
  Vec3 offset;  // centimetres
};

// A Mixamo character's skeleton (the body; no fingers), T-pose, y up, facing +z: the joint names
// Mixamo's auto-rigger writes, proportions of its default character (175 cm).
const Bone kMixamo[] = {
    {"Hips", "", {0, 0, 0}},
    {"Spine", "Hips", {0, 9.9, -0.5}},
    {"Spine1", "Spine", {0, 11.7, 0}},
    {"Spine2", "Spine1", {0, 13.4, 0}},
    {"Neck", "Spine2", {0, 15.0, 1.0}},
    {"Head", "Neck", {0, 10.3, 3.2}},
    {"LeftShoulder", "Spine2", {6.1, 9.1, 0.8}},
    {"LeftArm", "LeftShoulder", {12.9, 0, 0}},
    {"LeftForeArm", "LeftArm", {27.4, 0, 0}},
    {"LeftHand", "LeftForeArm", {28.2, 0, 0}},
    {"RightShoulder", "Spine2", {-6.1, 9.1, 0.8}},
    {"RightArm", "RightShoulder", {-12.9, 0, 0}},
    {"RightForeArm", "RightArm", {-27.4, 0, 0}},
    {"RightHand", "RightForeArm", {-28.2, 0, 0}},
    {"LeftUpLeg", "Hips", {9.1, -6.7, -0.3}},
    {"LeftLeg", "LeftUpLeg", {0, -44.0, 0.4}},
    {"LeftFoot", "LeftLeg", {0, -42.5, -2.6}},
    {"LeftToeBase", "LeftFoot", {0, -7.2, 13.1}},
    {"RightUpLeg", "Hips", {-9.1, -6.7, -0.3}},
    {"RightLeg", "RightUpLeg", {0, -44.0, 0.4}},
    {"RightFoot", "RightLeg", {0, -42.5, -2.6}},
    {"RightToeBase", "RightFoot", {0, -7.2, 13.1}},
};
const std::map<std::string, Vec3> kMixamoEnds = {
    {"Head", {0, 18.0, 0}}, {"LeftHand", {9.0, 0, 0}}, {"RightHand", {-9.0, 0, 0}},
    {"LeftToeBase", {0, 0, 8.0}}, {"RightToeBase", {0, 0, 8.0}}};

Skeleton mixamo() {
  Skeleton sk;
  for (const Bone& b : kMixamo) {
    Joint j;
    j.name = fmt::format("mixamorig:{}", b.name);
    j.parent = *b.parent ? sk.find(fmt::format("mixamorig:{}", b.parent)) : -1;
    j.offset = b.offset;
    j.channels = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
    if (j.parent < 0)
      j.channels.insert(j.channels.begin(), {Channel::kXposition, Channel::kYposition, Channel::kZposition});
    if (const auto end = kMixamoEnds.find(b.name); end != kMixamoEnds.end()) {
      j.has_end_site = true;
      j.end_site = end->second;
    }
    sk.joints.push_back(j);
  }
  return sk;
}

}  // namespace

const std::vector<std::string>& rig_presets() {
  static const std::vector<std::string> names = {"mixamo"};
  return names;
}

std::string rig_preset_hierarchy(const std::string& name) {
  if (name == "mixamo") return bvh_hierarchy(mixamo());
  return "";
}

}  // namespace motion
