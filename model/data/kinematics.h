#pragma once
// Forward kinematics: joint world positions from BVH channel values. A joint's rotation channels
// compose in file order (Z Y X means R = Rz * Ry * Rx); its position channels, if any, replace the
// matching components of its offset (the usual reading of a BVH root, and bandai's reading of
// every joint: bvh.h, fold_translation_channels).
#include <vector>

#include "model/data/rotation.h"
#include "model/data/skeleton.h"

namespace motion {

// World positions of every joint for one frame, metres, x y z per joint (skeleton order).
std::vector<double> joint_positions(const Skeleton& skeleton, const double* frame_values);
// All frames: frames x joints x 3.
std::vector<double> joint_positions(const Motion& motion);

// The pieces, in file units: a joint's local rotation and translation from its channel values
// (`channel_values` points at the joint's first channel), and every joint's world rotation and
// position for one frame.
Mat3 joint_rotation(const Joint& joint, const double* channel_values);
Vec3 joint_translation(const Joint& joint, const double* channel_values);
void forward_kinematics(const Skeleton& skeleton, const double* frame_values, std::vector<Mat3>& world_rotation,
                        std::vector<Vec3>& world_position);
// The same for the joints flagged in `needed` only (ancestor-closed: a flagged joint's parent is
// flagged); the other joints' entries are left as they were.
void forward_kinematics(const Skeleton& skeleton, const double* frame_values, const std::vector<char>& needed,
                        std::vector<Mat3>& world_rotation, std::vector<Vec3>& world_position);

}  // namespace motion
