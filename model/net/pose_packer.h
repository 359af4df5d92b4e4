#pragma once
// The torch side of PoseShape: packing, unpacking and per-joint statistics as tensor operations.
#include <torch/torch.h>

#include "model/net/pose_shape.h"

namespace motion {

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
