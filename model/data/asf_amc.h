#pragma once
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "model/data/skeleton.h"

namespace motion {

// One ASF bone as the file gives it (angles converted to degrees).
struct AsfBone {
  int id = 0;
  std::string name;
  std::array<double, 3> direction{};  // unit vector, world frame at rest
  double length = 0;                  // file units
  std::array<double, 3> axis{};       // x y z angles of the bone's local frame, degrees
  std::string axis_order = "XYZ";     // applied in this order: "XYZ" means C = Rz * Ry * Rx
  std::vector<std::string> dofs;      // "rx", "ry", "rz" in file order
  std::vector<std::pair<double, double>> limits;  // one per dof, degrees (may be +-inf)
  int parent = -1;                    // index into Asf::bones, -1 for the root
};

struct Asf {
  std::string name;
  double length_unit = 1;             // ":units length": file units are inches / length_unit
  bool degrees = true;                // ":units angle"
  std::vector<std::string> root_order = {"TX", "TY", "TZ", "RX", "RY", "RZ"};
  std::string root_axis = "XYZ";
  std::array<double, 3> root_position{}, root_orientation{};
  std::vector<AsfBone> bones;         // file order
  std::vector<int> order;             // bone indices, parents before children (depth first)
  double unit_metres() const { return 0.0254 / length_unit; }
};

// Throws ParseError naming file and line.
Asf parse_asf(const std::string& text, const std::string& name);
// The BVH-style skeleton of an ASF: joint "root" (6 channels) then one joint per bone at the
// bone's start, each with channels Zrotation Yrotation Xrotation; offsets are the parent bone's
// direction * length; leaf bones get an End Site at their end.
Skeleton asf_skeleton(const Asf& asf);
// AMC frames on that skeleton: each bone's local rotation C * M * C^-1 (C: the ASF axis frame,
// M: the AMC dof rotations in dof order) re-expressed as Z Y X Euler angles, so FK matches.
Motion parse_amc(const Asf& asf, const std::string& amc_text, const std::string& amc_name);

// Reads an ASF skeleton and an AMC motion on it (CMU's own format) into the same skeleton +
// motion representation BVH gives: offsets from direction*length, ASF axis frames folded into
// local rotations. Throws ParseError naming file and line.
Motion read_asf_amc(const std::string& asf_path, const std::string& amc_path);
Motion parse_asf_amc(const std::string& asf_text, const std::string& asf_name,
                     const std::string& amc_text, const std::string& amc_name);

}  // namespace motion
