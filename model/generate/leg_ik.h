#pragma once
// Two-bone IK of a leg (hip, knee, ankle) on BVH channel values: the foot lock's (foot_lock.h)
// and retargeting's (retarget.h) way of putting an ankle where a foot should be.
#include <array>
#include <string>
#include <vector>

#include "model/data/rotation.h"
#include "model/data/skeleton.h"

namespace motion {

struct LegChain {
  int hip = -1, knee = -1, ankle = -1;
  std::array<int, 3> rotation_channel{};      // first rotation channel of hip, knee, ankle
  std::array<std::array<int, 3>, 3> axes{};   // their Euler axes in channel order
};
// The chain above `ankle` (its parent the knee, the knee's the hip). Throws InvalidArgument,
// starting with `what`, when there is no knee and hip or one of the three lacks three rotation
// channels about distinct axes.
LegChain leg_chain(const Skeleton& skeleton, int ankle, const std::string& what);

// Bends hip and knee so the ankle reaches `target` (Holden's form); the ankle keeps its world
// orientation. `rot` and `pos` are the frame's world rotations and positions before (they are
// not updated); only the three joints' rotation channels change.
void solve_leg(const Skeleton& skeleton, const LegChain& leg, const Vec3& target, std::vector<double>& channels,
               const std::vector<Mat3>& rot, const std::vector<Vec3>& pos);

}  // namespace motion
