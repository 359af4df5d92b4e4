#pragma once
// motionctl's output-space flags (--root-motion, --up, --facing, --unit, --target-rig,
// --joint-map) as a v1::OutputSpace, and the root-motion CSV it writes for in-place output.
#include <cstdint>
#include <string>

#include "motion/v1/motion.pb.h"

namespace motion::client {

struct OutputArgs {
  std::string root_motion = "world";  // world | in_place
  std::string up;                     // "" (y) | y | z
  std::string facing;                 // "" (the up axis's default) | +x -x +y -y +z -z (x = +x)
  std::string unit;                   // "" (the format's) | cm | m
  std::string root_motion_out;        // stream: the in-place root motion as CSV
  std::string target_rig;             // "" | a preset name (mixamo) | a BVH file's path
  std::string joint_map;              // "" | a file of "rig_joint model_joint" lines
};

// Throws std::invalid_argument naming the flag (and the file and line); the server checks the
// combination (a facing axis along up, features with other axes) and the rig, and names the field.
v1::OutputSpace parse_output(const OutputArgs& args);
bool is_default(const v1::OutputSpace& output);

// What a header says retargeting matched, as a line for stderr; "" without a rig.
std::string retargeting_line(const v1::Retargeting& retargeting);

// One CSV line per frame: index, dt (s), velocity x y z (unit/s, the character's frame),
// turn rate (rad/s about up).
std::string root_motion_csv_header();
std::string root_motion_csv_line(int64_t index, const v1::RootMotion& motion);

}  // namespace motion::client
