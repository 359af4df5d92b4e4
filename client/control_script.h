#pragma once
// Steering from the command line (motionctl stream/generate): --heading, --speed, --gait and a
// motion style as one Control, and a --control-script file of timed controls, so a steered run is
// reproducible (OpenSession.controls / GenerateRequest.controls apply at exact frames).
//
// A script line: TIME field=value [field=value ...], TIME in seconds of motion time (>= 0),
// fields heading (degrees), speed (m/s), gait, style (a motion style), path (waypoints, as
// --path); '#' starts a comment.
//
// A path (--path, path=): waypoints "X,Y,Z[@SPEED]" separated by ';', in the output's axes and
// unit (Control.path: the up coordinate is ignored), each optionally with its speed in m/s.
#include <optional>
#include <string>
#include <vector>

#include "motion/v1/motion.pb.h"

namespace motion::client {

struct ControlArgs {
  std::optional<double> heading, speed;
  std::string gait, motion_style;
  std::string path;    // --path
  std::string script;  // --control-script FILE
  bool empty() const { return !heading && !speed && gait.empty() && motion_style.empty() && path.empty(); }
};

// Throws std::invalid_argument starting with `where` for a malformed path.
v1::Control to_control(const ControlArgs& args, const std::string& where = "--path");
// The script's lines as timed controls at `fps` (the model's), in order of time; throws
// std::invalid_argument naming the file and line of a malformed one.
std::vector<v1::TimedControl> read_control_script(const std::string& path, double fps);
// --style: "ones" or "current" is the AdaIN style input (OpenSession.style); any other name is
// a motion style (Control.motion_style), moved from `style` into `control`.
void take_motion_style(std::string& style, ControlArgs& control);

}  // namespace motion::client
