#include "model/generate/steering.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "model/data/error.h"

namespace motion {

ControlRange control_range(const ControlStats& stats) {
  // max_turn is the facing change over the control's last horizon (1 s).
  return {stats.label_speed, stats.speed_min, stats.speed_max, stats.max_turn / kControlHorizonSeconds.back(),
          stats.styles};
}

void check_control(const ControlRange& range, const ControlRequest& r, const std::string& field) {
  if (r.heading && !std::isfinite(*r.heading))
    throw InvalidArgument(field + ".heading_deg: must be finite");
  if (r.speed && !(*r.speed >= range.speed_min && *r.speed <= range.speed_max))
    throw InvalidArgument(fmt::format("{}.speed_mps: {} is outside the model's range [{:.2f}, {:.2f}] m/s", field,
                                      *r.speed, range.speed_min, range.speed_max));
  if (!r.gait.empty() && !range.gait_speed.count(r.gait)) {
    std::vector<std::string> known;
    for (const auto& [name, speed] : range.gait_speed) known.push_back(name);
    throw InvalidArgument(fmt::format("{}.gait: '{}' is not a gait of the model ({})", field, r.gait, fmt::join(known, ", ")));
  }
  if (r.path.size() > kMaxWaypoints)
    throw InvalidArgument(fmt::format("{}.path: {} waypoints, at most {}", field, r.path.size(), kMaxWaypoints));
  for (size_t i = 0; i < r.path.size(); ++i) {
    const Waypoint& w = r.path[i];
    if (!(std::abs(w.x) <= kMaxWaypointMetres && std::abs(w.z) <= kMaxWaypointMetres))
      throw InvalidArgument(fmt::format("{}.path[{}]: the point must be finite and within {:.0f} km of the origin",
                                        field, i, kMaxWaypointMetres / 1000));
    if (w.speed != 0 && !(w.speed >= range.speed_min && w.speed <= range.speed_max))
      throw InvalidArgument(fmt::format("{}.path[{}].speed_mps: {} is outside the model's range [{:.2f}, {:.2f}] m/s",
                                        field, i, w.speed, range.speed_min, range.speed_max));
  }
  if (!r.motion_style.empty() &&
      std::find(range.motion_styles.begin(), range.motion_styles.end(), r.motion_style) == range.motion_styles.end())
    throw InvalidArgument(fmt::format("{}.motion_style: '{}' is not a motion style of the model ({})", field,
                                      r.motion_style,
                                      range.motion_styles.empty() ? "it has none" : fmt::format("{}", fmt::join(range.motion_styles, ", "))));
}

void apply_control(const ControlRange& range, const ControlRequest& r, ControlTarget& target) {
  if (r.heading) {
    target.heading = *r.heading;
    target.path.clear();
  }
  if (!r.path.empty()) target.path = r.path;
  if (r.speed)
    target.speed = *r.speed;
  else if (!r.gait.empty())
    target.speed = range.gait_speed.at(r.gait);
  if (!r.motion_style.empty())
    target.style = static_cast<int>(
        std::find(range.motion_styles.begin(), range.motion_styles.end(), r.motion_style) - range.motion_styles.begin());
}

void follow_path(ControlTarget& target, double x, double z) {
  auto& path = target.path;
  size_t done = 0;
  while (done < path.size() && std::hypot(path[done].x - x, path[done].z - z) <= kWaypointReachedMetres) ++done;
  if (done == path.size()) {
    path.clear();
    return;
  }
  path.erase(path.begin(), path.begin() + static_cast<std::ptrdiff_t>(done));
  // Facing +z at heading 0, x to its left (SessionState::heading's convention).
  target.heading = std::atan2(path.front().x - x, path.front().z - z);
  if (path.front().speed > 0) target.speed = path.front().speed;
}

}  // namespace motion
