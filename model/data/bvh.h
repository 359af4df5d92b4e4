#pragma once
#include <string>

#include "model/data/skeleton.h"

namespace motion {

// Reads BVH text. `name` is used in error messages ("walk.bvh:12: ..."). Throws ParseError.
Motion parse_bvh(const std::string& text, const std::string& name, double unit_metres = 0.01);
Motion read_bvh(const std::string& path, double unit_metres = 0.01);
// Writes BVH text; values are printed with `precision` significant digits.
std::string bvh_hierarchy(const Skeleton& skeleton);
std::string write_bvh(const Motion& motion, int precision = 9);
void write_bvh_file(const Motion& motion, const std::string& path, int precision = 9);

// BVH leaves open what a non-root joint's position channels mean. parse_bvh keeps them as
// channels, and kinematics.h reads them as replacing the joint's OFFSET; some exporters mean
// OFFSET + channels instead, so no file is rewritten on a guess. A release whose files are known
// to carry every joint's whole local translation in its channels under a static root
// (has_translation_channels in dataset.h: bandai) is folded into the shape features.h needs:
// the root's one child joint becomes the root, the old root's transform composed into it frame
// by frame (its translation all in channels, OFFSET 0); every other joint's translation becomes
// its OFFSET (the channel values of frame 1, replacing the file's OFFSET) and it keeps its
// rotation channels in file order. FK of the result equals FK of the input. ParseError, naming
// `name`, the joint and the frame, when a joint's translation moves more than `tolerance_metres`
// from frame 1's (that is motion, which an OFFSET would lose), or when the root has other than
// one joint below it.
Motion fold_translation_channels(const Motion& raw, const std::string& name, double tolerance_metres = 1e-5);

}  // namespace motion
