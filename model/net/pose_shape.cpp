#include "model/net/pose_shape.h"

#include <map>

#include "model/data/error.h"

namespace motion {

PoseShape PoseShape::make(const std::vector<int>& joint_of, const std::vector<bool>& constant) {
  if (joint_of.empty()) throw InvalidArgument("pose shape: the feature layout is empty");
  if (constant.size() != joint_of.size())
    throw InvalidArgument("pose shape: " + std::to_string(constant.size()) +
                          " constant flags for " + std::to_string(joint_of.size()) + " features");
  PoseShape s;
  s.dim = static_cast<int>(joint_of.size());
  std::map<int, int> dense;            // skeleton joint -> dense index, in order of appearance
  std::map<int, int> count;
  for (int j : joint_of) {
    if (!dense.count(j)) dense.emplace(j, static_cast<int>(dense.size()));
    ++count[j];
  }
  for (int j : joint_of) s.joint_of.push_back(dense.at(j));
  s.joints = static_cast<int>(dense.size());
  std::map<int, int> histogram;        // features per joint -> how many joints
  for (auto& [j, n] : count) ++histogram[n];
  int best = 0;
  for (auto& [n, joints] : histogram)
    if (joints > best || (joints == best && n > s.width)) best = joints, s.width = n;
  for (auto& [j, n] : count) s.positions += (n + s.width - 1) / s.width;
  for (bool c : constant) s.modelled.push_back(!c);
  return s;
}

PosePacker::PosePacker(const PoseShape& shape) : shape_(shape) {
  const int D = shape.dim, W = shape.width, P = shape.positions, J = shape.joints;
  std::vector<int64_t> pack(static_cast<size_t>(P) * W, D), unpack(D, 0);
  // Features of one joint are contiguous in position space, joints in order of first feature.
  std::vector<std::vector<int>> features(J);
  for (int d = 0; d < D; ++d) features[shape.joint_of[d]].push_back(d);
  int slot = 0;
  for (int j = 0; j < J; ++j) {
    for (size_t k = 0; k < features[j].size(); ++k) {
      pack[slot + k] = features[j][k];
      unpack[features[j][k]] = slot + static_cast<int>(k);
    }
    slot += static_cast<int>((features[j].size() + W - 1) / W) * W;
  }
  pack_index_ = torch::tensor(pack, torch::kLong);
  unpack_index_ = torch::tensor(unpack, torch::kLong);
  mean_matrix_ = torch::zeros({D, J});
  for (int j = 0; j < J; ++j)
    for (int d : features[j]) mean_matrix_[d][j] = 1.0f / static_cast<float>(features[j].size());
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
