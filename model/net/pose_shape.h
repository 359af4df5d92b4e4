#pragma once
// How a pose vector (B, D) becomes the network's 1-D signal over joints (B, W, P): each joint's
// features fill W channels of one position; a joint with more than W features (the root: height,
// orientation, heading change, displacement) spills onto extra positions, zero padded. W is the
// most common per-joint feature count (3 Euler angles), so nothing assumes one skeleton.
#include <vector>

#include <torch/torch.h>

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

// Precomputed index tensors for packing, unpacking and per-joint statistics.
class PosePacker {
 public:
  explicit PosePacker(const PoseShape& shape);
  const PoseShape& shape() const { return shape_; }
  torch::Tensor pack(const torch::Tensor& x) const;    // (B, D) -> (B, W, P)
  torch::Tensor unpack(const torch::Tensor& s) const;  // (B, W, >=P) -> (B, D), cropped to P
  torch::Tensor mask() const { return mask_; }         // (D) 1 for modelled channels
  // Equations 3-4: mean and (population) std of each joint's features, each (B, J); with
  // `whole_pose` one mean and std over all features, each (B, 1).
  std::pair<torch::Tensor, torch::Tensor> stats(const torch::Tensor& x, bool whole_pose) const;
  // Root mean square of each joint's features, (B, J), differentiable at zero.
  torch::Tensor rms(const torch::Tensor& x) const;

 private:
  PoseShape shape_;
  torch::Tensor pack_index_;    // (P*W) feature index or D (the zero pad column)
  torch::Tensor unpack_index_;  // (D) position*W + channel
  torch::Tensor mean_matrix_;   // (D, J) averaging weights
  torch::Tensor mask_;
};

}  // namespace motion
