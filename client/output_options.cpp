#include "client/output_options.h"

#include <fmt/format.h>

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
  return out;
}

bool is_default(const v1::OutputSpace& o) {
  return o.root_motion() != v1::ROOT_MOTION_MODE_IN_PLACE && o.up_axis() == v1::AXIS_UNSPECIFIED &&
         o.facing_axis() == v1::AXIS_UNSPECIFIED && o.unit() == v1::LENGTH_UNIT_UNSPECIFIED;
}

std::string root_motion_csv_header() { return "index,dt,velocity_x,velocity_y,velocity_z,turn_rate\n"; }

std::string root_motion_csv_line(int64_t index, const v1::RootMotion& m) {
  return fmt::format("{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", index, m.dt(), m.velocity_x(),
                     m.velocity_y(), m.velocity_z(), m.turn_rate());
}

}  // namespace motion::client
