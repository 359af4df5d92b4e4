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

}  // namespace motion
