#pragma once
// The control signal a model can be conditioned on (model.control; docs/MODEL.md "Control"): the
// root's desired future over the next second, as Learned Motion Matching and PFNN query it. At
// three horizons (1/3, 2/3 and 1 s) the root's planar position in the current facing frame
// (forward, side; metres) and its facing there relative to now (sin, cos): 12 numbers. Training
// reads them from the real clip's future; a steered session from a desired heading and speed
// (desired_control). Torch-free.
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/features.h"

namespace motion {

inline constexpr int kControlHorizons = 3;
inline constexpr int kControlSize = 4 * kControlHorizons;
inline constexpr std::array<double, kControlHorizons> kControlHorizonSeconds = {1.0 / 3, 2.0 / 3, 1.0};

// Per frame of a raw feature clip (FeatureLayout's heading change and displacement, file units),
// its control: frames x kControlSize, row-major. Past the clip's end the root keeps the mean
// heading change and displacement of its last `tail` frames (a take ends mid-stride, not at rest).
std::vector<float> control_features(const FeatureClip& clip, double fps, double unit_metres, int tail = 10);

struct Dataset;

// What a model's manifest records of its training data's control ("control"): the normaliser of
// the 12 values (sin and cos, within [-1, 1] and nearly constant on straight walks, have their
// deviation floored at 0.1 so a turn no walk made is not read as hundreds of deviations), and
// each label's median root speed (m/s), an unsteered session's speed.
// `max_turn`: the 99th percentile of the facing change over the control's last horizon (rad), the
// most a session's desired future turns within it. `speed_min` and `speed_max`: the 1st and 99th
// percentile of the ground speed over that horizon (m/s), the speeds a client may ask for.
// `styles`: model.motion_styles, whose one-hot follows the 12 values (a take's style in training).
struct ControlStats {
  Normalizer normalizer;
  std::map<std::string, double> label_speed;
  double max_turn = M_PI;
  double speed_min = 0, speed_max = 0;
  std::vector<std::string> styles;
  int size() const { return kControlSize + static_cast<int>(styles.size()); }  // values per frame
};
inline constexpr float kControlStdFloor = 0.1f;
// Over its train split; `styles` as ControlStats::styles.
ControlStats fit_control_stats(const Dataset& dataset, const std::vector<std::string>& styles);
// One clip's controls, normalised by `stats`, then its style's one-hot: frames x stats.size()
// (all zero for a take of none of stats.styles: a style not given).
std::vector<float> normalized_controls(const FeatureClip& clip, const Dataset& dataset, const ControlStats& stats);
void to_json(nlohmann::json& j, const ControlStats& s);
void from_json(const nlohmann::json& j, ControlStats& s);  // ParseError naming a bad field

// What a steered session asks for: a facing (world yaw about the up axis, radians, as
// SessionState::heading) and a speed (m/s).
// A path's point on the ground (the model's axes: x and z, metres from the session's origin) and
// the speed to walk to it at (m/s; 0: the target's speed as it is).
struct Waypoint {
  double x = 0, z = 0;
  double speed = 0;
};
struct ControlTarget {
  double heading = 0;
  double speed = 0;
  int style = 0;  // index into ControlStats::styles (models with motion styles)
  // Points still to walk to, in order (follow_path in steering.h turns `heading` to the first).
  std::vector<Waypoint> path = {};
};

// The control of a character at `heading` moving at `speed` (m/s) that turns towards the target's
// heading, by at most `max_turn` radians over the last horizon, and changes to its speed, as a
// critically damped spring of `halflife` seconds (the motion-matching "simulation" of the desired
// trajectory), walking where it faces: out receives kControlSize values. The cap keeps a U-turn
// request inside what the data turned within a second (uncapped, 180 degrees at 1 s is 12
// deviations from any take); the session turns on as its heading comes round.
void desired_control(double heading, double speed, const ControlTarget& target, double halflife, double max_turn,
                     float* out);

}  // namespace motion
