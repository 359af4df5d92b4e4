#include "model/data/control.h"

#include <algorithm>
#include <cmath>

#include "model/data/dataset.h"
#include "model/data/error.h"

namespace motion {
namespace {

// One control's layout: per horizon forward, side, sin and cos of the facing.
void write_horizon(float* out, int h, double forward, double side, double facing) {
  out[4 * h] = static_cast<float>(forward);
  out[4 * h + 1] = static_cast<float>(side);
  out[4 * h + 2] = static_cast<float>(std::sin(facing));
  out[4 * h + 3] = static_cast<float>(std::cos(facing));
}

}  // namespace

std::vector<float> control_features(const FeatureClip& clip, double fps, double unit_metres, int tail) {
  std::vector<float> out(static_cast<size_t>(clip.frames) * kControlSize, 0.0f);
  if (clip.frames == 0) return out;
  const int h = FeatureLayout::kHeadingChange, d = FeatureLayout::kDisplacement;
  // What the root keeps doing past the clip's end: its last frames' mean step.
  double tail_turn = 0, tail_x = 0, tail_z = 0;
  const int first_tail = std::max(0, clip.frames - tail);
  for (int f = first_tail; f < clip.frames; ++f)
    tail_turn += clip.frame(f)[h], tail_x += clip.frame(f)[d], tail_z += clip.frame(f)[d + 1];
  const int n_tail = clip.frames - first_tail;
  tail_turn /= n_tail, tail_x /= n_tail, tail_z /= n_tail;
  std::array<int, kControlHorizons> at{};
  for (int i = 0; i < kControlHorizons; ++i) at[i] = std::max(1, static_cast<int>(std::lround(kControlHorizonSeconds[i] * fps)));
  for (int t = 0; t < clip.frames; ++t) {
    // Integrated as the generator integrates a session's root (relative to frame t's heading).
    double facing = 0, x = 0, z = 0;
    int next = 0;
    for (int j = t + 1; next < kControlHorizons; ++j) {
      const bool inside = j < clip.frames;
      const double turn = inside ? clip.frame(j)[h] : tail_turn, dx = inside ? clip.frame(j)[d] : tail_x,
                   dz = inside ? clip.frame(j)[d + 1] : tail_z;
      const double c = std::cos(facing), s = std::sin(facing);
      x += c * dx + s * dz;
      z += -s * dx + c * dz;
      facing += turn;
      if (j - t == at[next]) write_horizon(&out[static_cast<size_t>(t) * kControlSize], next++, z * unit_metres, x * unit_metres, facing);
    }
  }
  return out;
}

ControlStats fit_control_stats(const Dataset& dataset, const std::vector<std::string>& styles) {
  const double fps = dataset.config.fps, unit = dataset.layout.skeleton.unit_metres;
  std::vector<FeatureClip> clips;
  std::map<std::string, std::vector<double>> speeds;
  for (const FeatureClip& c : dataset.train) {
    FeatureClip k;
    k.dim = kControlSize;
    k.frames = c.frames;
    k.values = control_features(c, fps, unit);
    clips.push_back(std::move(k));
    for (int f = 0; f < c.frames; ++f)
      speeds[c.label].push_back(std::hypot(c.frame(f)[FeatureLayout::kDisplacement],
                                           c.frame(f)[FeatureLayout::kDisplacement + 1]) * unit * fps);
  }
  ControlStats s;
  s.styles = styles;
  std::vector<double> turns, ground_speeds;
  for (const FeatureClip& k : clips)
    for (int f = 0; f < k.frames; ++f) {
      const float* last = k.frame(f) + 4 * (kControlHorizons - 1);
      turns.push_back(std::abs(std::atan2(last[2], last[3])));
      ground_speeds.push_back(std::hypot(last[0], last[1]) / kControlHorizonSeconds.back());
    }
  auto percentile = [](std::vector<double>& v, int p) {
    std::nth_element(v.begin(), v.begin() + v.size() * p / 100, v.end());
    return v[v.size() * p / 100];
  };
  s.max_turn = percentile(turns, 99);
  s.speed_min = percentile(ground_speeds, 1);
  s.speed_max = percentile(ground_speeds, 99);
  s.normalizer = Normalizer::fit(clips, kControlStdFloor);
  s.normalizer.constant.assign(kControlSize, false);  // a steered session may ask what no take did
  for (auto& [label, v] : speeds) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    s.label_speed[label] = v[v.size() / 2];
  }
  return s;
}

std::vector<float> normalized_controls(const FeatureClip& clip, const Dataset& dataset, const ControlStats& stats) {
  std::vector<float> v = control_features(clip, dataset.config.fps, dataset.layout.skeleton.unit_metres);
  stats.normalizer.normalize(v);
  if (stats.styles.empty()) return v;
  const size_t S = stats.styles.size(), style = std::find(stats.styles.begin(), stats.styles.end(), clip.style) -
                                                 stats.styles.begin();
  std::vector<float> out(static_cast<size_t>(clip.frames) * (kControlSize + S), 0.0f);
  for (int f = 0; f < clip.frames; ++f) {
    std::copy_n(v.begin() + static_cast<size_t>(f) * kControlSize, kControlSize, out.begin() + f * (kControlSize + S));
    if (style < S) out[f * (kControlSize + S) + kControlSize + style] = 1;
  }
  return out;
}

void to_json(nlohmann::json& j, const ControlStats& s) {
  j = {{"mean", s.normalizer.mean}, {"std", s.normalizer.std}, {"label_speed_mps", s.label_speed},
       {"max_turn_rad", s.max_turn}, {"speed_range_mps", {s.speed_min, s.speed_max}}, {"styles", s.styles}};
}

void from_json(const nlohmann::json& j, ControlStats& s) {
  try {
    s.normalizer.mean = j.at("mean").get<std::vector<float>>();
    s.normalizer.std = j.at("std").get<std::vector<float>>();
    s.label_speed = j.at("label_speed_mps").get<std::map<std::string, double>>();
    s.max_turn = j.at("max_turn_rad").get<double>();
    const auto range = j.at("speed_range_mps").get<std::array<double, 2>>();
    s.speed_min = range[0];
    s.speed_max = range[1];
    s.styles = j.value("styles", std::vector<std::string>{});
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(std::string("manifest control: ") + e.what());
  }
  if (s.normalizer.mean.size() != kControlSize || s.normalizer.std.size() != kControlSize)
    throw ParseError("manifest control: mean and std need " + std::to_string(kControlSize) + " values each");
  for (float v : s.normalizer.std)
    if (!(v > 0) || !std::isfinite(v)) throw ParseError("manifest control: std values must be positive and finite");
  if (!(s.max_turn > 0 && s.max_turn <= M_PI)) throw ParseError("manifest control: max_turn_rad must be in (0, pi]");
  if (!(s.speed_min >= 0 && s.speed_max > s.speed_min && std::isfinite(s.speed_max)))
    throw ParseError("manifest control: speed_range_mps must be [min, max] with 0 <= min < max");
  if (s.label_speed.empty()) throw ParseError("manifest control: label_speed_mps names no label");
  for (const auto& [label, v] : s.label_speed)
    if (!(v >= 0) || !std::isfinite(v)) throw ParseError("manifest control: label_speed_mps of " + label + " is not a speed");
  s.normalizer.constant.assign(kControlSize, false);
}

void desired_control(double heading, double speed, const ControlTarget& target, double halflife, double max_turn,
                     float* out) {
  // The turn the shortest way round, then a critically damped approach from rest (x* + (x0 -
  // x*)(1 + w t) e^-wt, w = 2 ln 2 / halflife) of the facing and of the speed.
  const double w = 2 * std::log(2.0) / halflife;
  auto approach = [w](double t) { return 1 - (1 + w * t) * std::exp(-w * t); };
  const double limit = max_turn / approach(kControlHorizonSeconds.back());
  const double turn = std::clamp(std::remainder(target.heading - heading, 2 * M_PI), -limit, limit);
  constexpr int kSubsteps = 60;  // per second: the path's positions to well under a centimetre
  double x = 0, z = 0, t = 0;
  int next = 0;
  const double dt = 1.0 / kSubsteps;
  for (int i = 1; next < kControlHorizons; ++i) {
    const double mid = t + dt / 2;
    const double facing = turn * approach(mid), v = speed + (target.speed - speed) * approach(mid);
    x += v * dt * std::sin(facing);
    z += v * dt * std::cos(facing);
    t = i * dt;
    if (std::abs(t - kControlHorizonSeconds[next]) < dt / 2) write_horizon(out, next++, z, x, turn * approach(t));
  }
}

}  // namespace motion
