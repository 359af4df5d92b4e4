#pragma once
// Pose features (docs/MODEL.md, "Pose as a signal over joints"): the vector x_t the model learns
// from, and its inverse.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "model/data/rotation.h"
#include "model/data/skeleton.h"

namespace motion {

// Raw (unnormalised) features of one clip: frames x dim, row-major.
struct FeatureClip {
  std::string trial;
  std::string label;
  int dim = 0;
  int frames = 0;
  std::vector<float> values;
  int phase = 0;                           // resampling phase the clip starts at
  bool mirrored = false;                   // a left/right mirrored copy
  std::string style = {};                  // its take's (IndexRow::style), else empty
  const float* frame(int f) const { return values.data() + static_cast<size_t>(f) * dim; }
};

// How a non-root joint's rotation is a feature: its Euler angles (radians, unwrapped over time;
// unbounded, so a model can wind a joint round and round) or the first two columns of its
// rotation matrix ("6d", Zhou et al. 2019: continuous and bounded by construction). The root's
// tilt with heading removed stays Euler in both (a small, non-winding range).
enum class RotationFormat { kEuler, k6d };
RotationFormat parse_rotation_format(const std::string& name);  // "euler" | "6d"; InvalidArgument

// How features are laid out for a skeleton. Feature order: root height, root orientation with
// heading removed (its rotation channels), heading change, planar displacement (2, heading
// frame), then every non-root joint's rotation: its rotation channels in file order (radians,
// unwrapped), or with k6d, for a joint with three rotation channels, r00 r10 r20 r01 r11 r21.
// Heading is the yaw about y (up) of the root's local z axis; the displacement from frame t-1 to
// t is expressed in frame t-1's heading frame (x' = cos h dx - sin h dz, z' = sin h dx + cos h dz).
// Lengths are in file units. Frame 0 repeats frame 1's heading change and displacement (a clip
// does not start from a standstill); the inverse places frame 0 at the start and ignores them.
// Non-root position channels (rare) are not features; from_features restores their offsets.
struct FeatureLayout {
  static constexpr int kHeight = 0, kRootRotation = 1, kHeadingChange = 4, kDisplacement = 5, kJointsBegin = 7;
  // The root's path: heading change and planar displacement, features [kHeadingChange, +3).
  static constexpr int kPathBegin = kHeadingChange, kPathSize = 3;

  Skeleton skeleton;                       // the source skeleton (channel order, offsets)
  int up_axis = 1;                         // y up for CMU BVH
  RotationFormat rotation = RotationFormat::kEuler;
  // Per joint: the Euler axes of a joint written as 6d (k6d and three rotation channels), empty
  // otherwise; computed once so from_features, which runs per generated frame, does not.
  std::vector<std::optional<std::array<int, 3>>> six_d_axes;
  std::vector<std::string> names;          // one per feature
  std::vector<int> joint_of;               // joint index each feature belongs to
  int dim() const { return static_cast<int>(names.size()); }

  static FeatureLayout for_skeleton(const Skeleton& skeleton,
                                    RotationFormat rotation = RotationFormat::kEuler);
};

// Motion -> features at the motion's own fps (resample() first for another fps). Throws
// InvalidArgument when the motion's joints or channels differ from the layout's.
FeatureClip to_features(const FeatureLayout& layout, const Motion& motion);
// Features -> BVH channel frames on layout.skeleton: frame 0 at the given start heading (radians)
// and planar position (file units), later frames integrating heading change and displacement.
// 6d columns are orthonormalised (Gram-Schmidt), so any finite values give a rotation.
Motion from_features(const FeatureLayout& layout, const FeatureClip& clip, double frame_time,
                     double start_heading = 0, double start_x = 0, double start_z = 0);
// One frame of from_features into `out` (the skeleton's channel_count() values), standing at
// `heading` and planar position (x, z); `euler` (one per joint) holds the Euler angles each joint
// had the frame before (each new set is the one nearest to them) and is updated. Allocation-free:
// the generator runs it per frame of every session.
void frame_channels(const FeatureLayout& layout, const float* features, double heading, double x,
                    double z, std::vector<Vec3>& euler, double* out);

// Resamples a motion to `fps` (rotations by quaternion slerp, translations linearly). With
// 120 -> 30 fps, `phase` in [0, 4) picks which source frame the output starts at.
Motion resample(const Motion& motion, double fps, int phase = 0);
// How many distinct phases resample() has at `fps` (4 for 120 -> 30; 1 when upsampling).
int resample_phases(const Motion& motion, double fps);
// A joint's three rotation axes in channel order (0 x, 1 y, 2 z); false unless it has exactly
// three rotation channels about distinct axes (then slerp and Euler re-decomposition apply).
bool euler_axes(const Joint& joint, std::array<int, 3>& axes);

// Left/right mirror (x negated), joints swapped by name (Left*/Right*, left*/right*, L*/R*,
// l*/r*, *_L/*_R; the first swap that names an existing joint). FK of the mirror is FK of the
// original with x negated and the joint pairs exchanged. Throws InvalidArgument for an asymmetric rig.
Motion mirror(const Motion& motion);
std::vector<int> mirror_pairs(const Skeleton& skeleton);  // counterpart of each joint (itself if none)
// True when every bone of the mirrored rig points within 25 degrees of the original's (CMU's: 14
// at most), so a mirrored clip's features pose the original skeleton as its mirror image. False
// for bandai's rig: its bones lie along their joints' local x, which the mirror reverses.
bool mirror_keeps_rig(const Skeleton& skeleton);

// Per-channel normalisation with a std floor; channels constant over the training set are
// marked constant: they keep their value and are not modelled.
struct Normalizer {
  static constexpr double kConstantRange = 1e-6;  // max - min at or below this: constant
  std::vector<float> mean, std;
  std::vector<bool> constant;
  static Normalizer fit(const std::vector<FeatureClip>& clips, float std_floor);
  void normalize(std::vector<float>& frame_values) const;    // in place, any number of frames
  void denormalize(std::vector<float>& frame_values) const;  // in place; constants restored
  float denormalized(size_t d, float value) const {         // one value of channel d
    return constant[d] ? mean[d] : value * std[d] + mean[d];
  }
};

}  // namespace motion
