#pragma once
// `motion-eval control`: how a steerable model (model.control) follows commands, measured on the
// engine the server runs (issue 43's heading and speed bars; docs/MODEL.md "Control"). Sessions
// from seeds of one label walk unsteered for `settle_s`, then get one command and run `hold_s`:
// - a turn of the target heading by each of `turns_deg`: the facing (the root's integrated
//   heading, circular mean over 1 s, since the pelvis yaws with every stride) against the
//   target: the time until it is within 10 degrees, the overshoot past the target, the steady
//   error over the last 2 s, and the share of sessions within 10 degrees 2.5 s after the command;
// - a speed at each of `speed_fractions` of the model's range: the ground speed over the last
//   3 s against the command, and the time until the 1 s speed is within 10% of it.
// - a path (Control.path) of `path_m` waypoints, placed in each session's facing frame at the
//   command, walked at the label's median speed: the root's mean distance from the polyline
//   (start, then the waypoints) until it reaches the last, and its arrival time against the
//   path's length over that speed (issue 43's path bars: <= 0.3 m, within 10%).
// Each row reports the median over sessions and the worst. Gait switches and motion styles are
// not measured here (docs/MODEL.md "Control").
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/generate/generator.h"

namespace motion::eval {

struct ControlReportConfig {
  std::string label = "walk";  // seed trials of this label
  int sessions = 8;
  double settle_s = 5, hold_s = 10;
  std::vector<double> turns_deg = {45, 90, -90, 180};
  std::vector<double> speed_fractions = {0.1, 0.5, 0.9};
  // Waypoints (metres forward, metres to the left of where the session faces at the command):
  // turns of 45, 45 and 76 degrees on the way; empty: no path row.
  std::vector<std::array<double, 2>> path_m = {{5, 0}, {9, 4}, {9, 9}, {4, 12}};
  uint64_t seed = 1;  // rng seed of session 0; session i uses seed + i
  void validate() const;  // InvalidArgument naming the field
};

// Throws InvalidArgument when the model takes no control or has no seed trial of the label.
nlohmann::json control_report(const Generator& generator, const ControlReportConfig& config);
std::string control_report_markdown(const nlohmann::json& report);

}  // namespace motion::eval
