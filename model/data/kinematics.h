#pragma once
// Forward kinematics: joint world positions from BVH channel values.
#include <vector>

#include "model/data/skeleton.h"

namespace motion {

// World positions of every joint for one frame, metres, x y z per joint (skeleton order).
std::vector<double> joint_positions(const Skeleton& skeleton, const double* frame_values);
// All frames: frames x joints x 3.
std::vector<double> joint_positions(const Motion& motion);

}  // namespace motion
