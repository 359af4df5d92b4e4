#include "client/output_options.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace motion::client {
namespace {

v1::Axis parse_axis(const std::string& name, const std::string& flag) {
  const std::string n = name.size() == 1 ? "+" + name : name;
  if (n == "+x") return v1::AXIS_POSITIVE_X;
  if (n == "-x") return v1::AXIS_NEGATIVE_X;
  if (n == "+y") return v1::AXIS_POSITIVE_Y;
  if (n == "-y") return v1::AXIS_NEGATIVE_Y;
  if (n == "+z") return v1::AXIS_POSITIVE_Z;
  if (n == "-z") return v1::AXIS_NEGATIVE_Z;
  throw std::invalid_argument(flag + " '" + name + "': expected +x, -x, +y, -y, +z or -z");
}

std::string read_text(const std::string& path, const std::string& flag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(flag + " '" + path + "': cannot read it");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A preset name, else a BVH file (its HIERARCHY; the server ignores a MOTION section).
void parse_rig(const OutputArgs& a, v1::TargetRig* rig) {
  if (a.target_rig.find('.') == std::string::npos && a.target_rig.find('/') == std::string::npos)
    rig->set_preset(a.target_rig);
  else
    rig->set_bvh_hierarchy(read_text(a.target_rig, "--target-rig"));
  if (a.joint_map.empty()) return;
  std::istringstream lines(read_text(a.joint_map, "--joint-map"));
  std::string line;
  for (int n = 1; std::getline(lines, line); ++n) {
    std::istringstream words(line.substr(0, line.find('#')));
    std::string rig_joint, model_joint, extra;
    if (!(words >> rig_joint)) continue;
    words >> model_joint;  // none: leave the rig joint unmatched
    if (words >> extra)
      throw std::invalid_argument(fmt::format("--joint-map {}:{}: expected 'rig_joint model_joint', got '{}'",
                                              a.joint_map, n, line));
    (*rig->mutable_joint_map())[rig_joint] = model_joint;
  }
}

}  // namespace

v1::OutputSpace parse_output(const OutputArgs& a) {
  v1::OutputSpace out;
  if (a.root_motion == "in_place")
    out.set_root_motion(v1::ROOT_MOTION_MODE_IN_PLACE);
  else if (a.root_motion != "world" && !a.root_motion.empty())
    throw std::invalid_argument("--root-motion '" + a.root_motion + "': expected world or in_place");
  if (a.up == "z")
    out.set_up_axis(v1::AXIS_POSITIVE_Z);
  else if (a.up != "y" && !a.up.empty())
    throw std::invalid_argument("--up '" + a.up + "': expected y or z");
  if (!a.facing.empty()) out.set_facing_axis(parse_axis(a.facing, "--facing"));
  if (a.unit == "cm")
    out.set_unit(v1::LENGTH_UNIT_CENTIMETRES);
  else if (a.unit == "m")
    out.set_unit(v1::LENGTH_UNIT_METRES);
  else if (!a.unit.empty())
    throw std::invalid_argument("--unit '" + a.unit + "': expected cm or m");
  if (!a.joint_map.empty() && a.target_rig.empty()) throw std::invalid_argument("--joint-map needs --target-rig");
  if (!a.target_rig.empty()) parse_rig(a, out.mutable_target_rig());
  return out;
}

bool is_default(const v1::OutputSpace& o) {
  return o.root_motion() != v1::ROOT_MOTION_MODE_IN_PLACE && o.up_axis() == v1::AXIS_UNSPECIFIED &&
         o.facing_axis() == v1::AXIS_UNSPECIFIED && o.unit() == v1::LENGTH_UNIT_UNSPECIFIED &&
         !o.has_target_rig();
}

std::string retargeting_line(const v1::Retargeting& r) {
  if (r.matches_size() == 0) return "";
  std::string pairs;
  for (const auto& m : r.matches()) pairs += fmt::format("{}{}={}", pairs.empty() ? "" : " ", m.rig_joint(), m.model_joint());
  return fmt::format("retargeted: {} rig joints matched ({}), leg scale {:.3f}\n", r.matches_size(), pairs, r.leg_scale());
}

std::string root_motion_csv_header() { return "index,dt,velocity_x,velocity_y,velocity_z,turn_rate\n"; }

std::string root_motion_csv_line(int64_t index, const v1::RootMotion& m) {
  return fmt::format("{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", index, m.dt(), m.velocity_x(),
                     m.velocity_y(), m.velocity_z(), m.turn_rate());
}

}  // namespace motion::client
