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

PoseSlots pose_slots(const PoseShape& shape) {
  const int D = shape.dim, W = shape.width, P = shape.positions, J = shape.joints;
  PoseSlots s;
  s.pack.assign(static_cast<size_t>(P) * W, D);
  s.unpack.assign(D, 0);
  // Features of one joint are contiguous in position space, joints in order of first feature.
  s.features.resize(J);
  for (int d = 0; d < D; ++d) s.features[shape.joint_of[d]].push_back(d);
  int slot = 0;
  for (int j = 0; j < J; ++j) {
    for (size_t k = 0; k < s.features[j].size(); ++k) {
      s.pack[slot + k] = s.features[j][k];
      s.unpack[s.features[j][k]] = slot + static_cast<int>(k);
    }
    slot += static_cast<int>((s.features[j].size() + W - 1) / W) * W;
  }
  return s;
}

}  // namespace motion
