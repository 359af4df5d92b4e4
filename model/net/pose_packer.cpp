#include "model/net/pose_packer.h"

namespace motion {

PosePacker::PosePacker(const PoseShape& shape) : shape_(shape) {
  const int D = shape.dim, J = shape.joints;
  const PoseSlots slots = pose_slots(shape);
  pack_index_ = torch::tensor(std::vector<int64_t>(slots.pack.begin(), slots.pack.end()), torch::kLong);
  unpack_index_ = torch::tensor(std::vector<int64_t>(slots.unpack.begin(), slots.unpack.end()), torch::kLong);
  mean_matrix_ = torch::zeros({D, J});
  for (int j = 0; j < J; ++j)
    for (int d : slots.features[j]) mean_matrix_[d][j] = 1.0f / static_cast<float>(slots.features[j].size());
  std::vector<float> m(shape.modelled.begin(), shape.modelled.end());
  mask_ = torch::tensor(m);
}

torch::Tensor PosePacker::pack(const torch::Tensor& x) const {
  const int64_t B = x.size(0);
  auto padded = torch::cat({x, torch::zeros({B, 1}, x.options())}, 1);
  return padded.index_select(1, pack_index_)
      .view({B, shape_.positions, shape_.width})
      .transpose(1, 2);
}

torch::Tensor PosePacker::unpack(const torch::Tensor& s) const {
  const int64_t B = s.size(0);
  auto flat = s.narrow(2, 0, shape_.positions).transpose(1, 2).reshape({B, -1});
  return flat.index_select(1, unpack_index_);
}

std::pair<torch::Tensor, torch::Tensor> PosePacker::stats(const torch::Tensor& x,
                                                          bool whole_pose) const {
  if (whole_pose) {
    auto mu = x.mean(1, true);
    auto var = (x - mu).pow(2).mean(1, true);
    return {mu, var.clamp_min(1e-12).sqrt()};
  }
  auto mu = x.matmul(mean_matrix_);
  auto var = (x * x).matmul(mean_matrix_) - mu * mu;
  return {mu, var.clamp_min(1e-12).sqrt()};
}

torch::Tensor PosePacker::rms(const torch::Tensor& x) const {
  return ((x * x).matmul(mean_matrix_) + 1e-8).sqrt();
}

}  // namespace motion
