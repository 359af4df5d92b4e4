#pragma once
// How a pose vector (B, D) becomes the network's 1-D signal over joints (B, W, P): each joint's
// features fill W channels of one position; a joint with more than W features (the root: height,
// orientation, heading change, displacement) spills onto extra positions, zero padded. W is the
// most common per-joint feature count (3 Euler angles), so nothing assumes one skeleton.
#include <vector>

namespace motion {

struct PoseShape {
  int dim = 0;                    // D
  int width = 0;                  // W
  int positions = 0;              // P
  int joints = 0;                 // J (joints that own features)
  std::vector<int> joint_of;      // D: joint (0..J-1, renumbered densely) of each feature
  std::vector<bool> modelled;     // D: false for channels constant over the training set

  // joint_of as given by FeatureLayout (skeleton joint indices), constant flags from Normalizer.
  static PoseShape make(const std::vector<int>& joint_of, const std::vector<bool>& constant);
};

// Where each feature goes in the (W, P) signal, as the packer and the native engine use it.
struct PoseSlots {
  std::vector<int> pack;    // P*W: position*W + channel -> feature index, or D (zero padding)
  std::vector<int> unpack;  // D: feature -> position*W + channel
  std::vector<std::vector<int>> features;  // J: the features of each joint
};
PoseSlots pose_slots(const PoseShape& shape);

}  // namespace motion
