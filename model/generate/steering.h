#pragma once
// Steering a session of a control model (model.control; docs/API.md "Steering"): what a client
// asks for (a heading, a speed, a gait, a motion style; unset keeps the last), checked against the
// real ranges of the model's training data, and applied to the session's ControlTarget.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "model/data/control.h"

namespace motion {

// What a steerable model can be asked for (ModelInfo::control), from its manifest's "control".
struct ControlRange {
  std::map<std::string, double> gait_speed;  // each training label's median speed, m/s
  double speed_min = 0, speed_max = 0;       // m/s
  double max_turn_rate = 0;                  // rad/s
  std::vector<std::string> motion_styles;    // ControlStats::styles; ControlTarget::style indexes it
};
ControlRange control_range(const ControlStats& stats);

// One command; heading in radians about the up axis, as SessionState::heading. A path replaces
// the target's (a target point is a path of one); a heading clears it.
struct ControlRequest {
  std::optional<double> heading;
  std::optional<double> speed;
  std::string gait, motion_style;
  std::vector<Waypoint> path;
  bool empty() const { return !heading && !speed && gait.empty() && motion_style.empty() && path.empty(); }
};
inline constexpr size_t kMaxWaypoints = 256;
// A waypoint counts as reached once the root is this close: it then turns to the next one.
inline constexpr double kWaypointReachedMetres = 0.5;
// How far from the origin a waypoint may be (1,000 km).
inline constexpr double kMaxWaypointMetres = 1e6;

// Throws InvalidArgument naming `field` (e.g. "set_control.control.speed_mps") when a value is not
// finite, out of the model's range, or an unknown gait or motion style.
void check_control(const ControlRange& range, const ControlRequest& request, const std::string& field);
// A checked request applied to a session's target: a gait sets its median speed unless the
// request gives a speed too.
void apply_control(const ControlRange& range, const ControlRequest& request, ControlTarget& target);
// Steers a target with a path from the root at (x, z) (metres, the model's axes): drops the
// waypoints reached, then faces the next at its speed. After the last the target keeps the
// heading and speed it had there: the character walks on (the models know no standing still).
void follow_path(ControlTarget& target, double x, double z);

}  // namespace motion
