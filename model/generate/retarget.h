#pragma once
// Retargeting the model's motion onto a client's rig (docs/API.md, "Retargeting"). Joints are
// matched by body part (rig_names.h) or a joint map; each matched joint takes the model joint's
// world rotation relative to the rest pose, corrected by the rotation that lines the rig's rest
// bones up with the model's (so an A-pose rig moves like a T-pose one); unmatched joints keep
// their rest rotation. The root's translation is scaled by the ratio of the rigs' leg lengths
// and each ankle is put, by the foot lock's two-bone IK (leg_ik.h), where the model's is
// (scaled alike), so a shorter or taller rig stands on the model's floor scaled, its feet
// planted where the model's are. Both rigs y up, facing +z, as BVH files are. Torch-free.
#include <map>
#include <string>
#include <vector>

#include "model/data/rotation.h"
#include "model/data/skeleton.h"
#include "model/generate/leg_ik.h"

namespace motion {

// What a client sends: its rig as BVH HIERARCHY text (a MOTION section after it is ignored) or
// a preset name, and rig joint name -> model joint name overrides ("" leaves a joint unmatched).
struct RigSpec {
  std::string bvh_hierarchy;
  std::string preset;
  std::map<std::string, std::string> joint_map;
  bool empty() const { return bvh_hierarchy.empty() && preset.empty() && joint_map.empty(); }
};
// Far beyond any character rig, and small enough that parsing one is quick.
inline constexpr size_t kMaxRigBytes = 256 * 1024;
inline constexpr size_t kMaxRigJoints = 1024;

// The presets (rig_preset.cpp): "mixamo", a Mixamo-named rig ("mixamorig:Hips", ...) of a
// Mixamo character's proportions in a T-pose.
const std::vector<std::string>& rig_presets();
std::string rig_preset_hierarchy(const std::string& name);  // "" for an unknown name
// The rig a spec names. Throws InvalidArgument naming what is wrong (both or neither of text
// and preset, an unknown preset, text over kMaxRigBytes or kMaxRigJoints, a parse error with
// its line).
Skeleton parse_rig(const RigSpec& spec);

struct JointMatch {
  std::string rig_joint, model_joint;
};

// One session's retargeting (stateful: each joint's Euler angles of the frame before, for
// continuity); copy it per session.
class Retarget {
 public:
  // Throws InvalidArgument naming the joint or map entry at fault: a rig whose names match no
  // convention, one without hips and both legs matched, a map naming joints neither skeleton
  // has or two rig joints for one model joint, a matched joint without three rotation channels,
  // no joint to carry the root's translation.
  Retarget(const Skeleton& model, const Skeleton& rig, const std::map<std::string, std::string>& joint_map);
  const Skeleton& rig() const { return rig_; }
  const std::vector<JointMatch>& matches() const { return matches_; }
  // Rig leg length over the model's (file units of each).
  double leg_scale() const { return scale_; }
  // One frame of the model's channel values -> the rig's (resized to its channel count).
  void apply(const double* model_channels, std::vector<double>& rig_channels);

 private:
  void match(const std::map<std::string, std::string>& joint_map);
  void check_legs();
  void align_rest();
  Mat3 alignment(int joint, const std::vector<Vec3>& model_rest, const std::vector<Vec3>& rig_rest) const;
  void set_rotations(std::vector<double>& out);
  void place_feet(std::vector<double>& out);

  Skeleton model_, rig_;
  std::vector<int> match_;      // per rig joint: its model joint, -1 unmatched
  std::vector<JointMatch> matches_;
  std::vector<int> rig_roles_;  // per role: the rig's joint (-1 none)
  std::vector<int> model_roles_;
  std::vector<Mat3> align_;     // per rig joint: rig rest directions -> the model's
  std::vector<double> rest_;    // the rig's rest channel values
  int hips_ = -1;               // the rig joint matched to the model's root
  int carrier_ = -1;            // the rig joint whose position channels carry the root's motion
  Vec3 carrier_to_hips_{};      // rest offsets from the carrier down to hips_
  std::array<LegChain, 2> legs_;
  std::array<int, 2> model_ankle_{};
  double scale_ = 1;
  std::vector<Vec3> euler_;     // per rig joint, radians
  std::vector<Mat3> model_rot_, rig_world_;
  std::vector<Vec3> model_pos_, rig_pos_;
};

}  // namespace motion
