#pragma once
// Pose features (DESIGN.md, Data): the vector x_t the model learns from, and its inverse.
#include <string>
#include <vector>

#include "model/data/skeleton.h"

namespace motion {

// Raw (unnormalised) features of one clip: frames x dim, row-major.
struct FeatureClip {
  std::string trial;
  std::string label;
  int dim = 0;
  int frames = 0;
  std::vector<float> values;
  const float* frame(int f) const { return values.data() + static_cast<size_t>(f) * dim; }
};

// How features are laid out for a skeleton. Feature order: root height, root orientation with
// heading removed (its rotation channels), heading change, planar displacement (2, heading
// frame), then every non-root joint's rotation channels in file order, radians, unwrapped.
struct FeatureLayout {
  Skeleton skeleton;                       // the source skeleton (channel order, offsets)
  int up_axis = 1;                         // y up for CMU BVH
  std::vector<std::string> names;          // one per feature
  std::vector<int> joint_of;               // joint index each feature belongs to
  int dim() const { return static_cast<int>(names.size()); }

  static FeatureLayout for_skeleton(const Skeleton& skeleton);
};

// Motion (any fps) -> features; `fps` > 0 resamples with quaternion slerp first.
FeatureClip to_features(const FeatureLayout& layout, const Motion& motion);
// Features -> BVH channel frames on layout.skeleton, integrating heading and displacement from
// the given start heading (radians) and planar position (file units).
Motion from_features(const FeatureLayout& layout, const FeatureClip& clip, double frame_time,
                     double start_heading = 0, double start_x = 0, double start_z = 0);

// Resamples a motion to `fps` (rotations by quaternion slerp, translations linearly). With
// 120 -> 30 fps, `phase` in [0, 4) picks which source frame the output starts at.
Motion resample(const Motion& motion, double fps, int phase = 0);

// Left/right mirror (x negated), joints swapped by name (Left*/Right*, L*/R*, l*/r*).
Motion mirror(const Motion& motion);

// Per-channel normalisation with a std floor; channels constant over the training set are
// marked constant: they keep their value and are not modelled.
struct Normalizer {
  std::vector<float> mean, std;
  std::vector<bool> constant;
  static Normalizer fit(const std::vector<FeatureClip>& clips, float std_floor);
  void normalize(std::vector<float>& frame_values) const;    // in place, any number of frames
  void denormalize(std::vector<float>& frame_values) const;  // in place; constants restored
};

}  // namespace motion
