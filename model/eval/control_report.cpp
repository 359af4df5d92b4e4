#include "model/eval/control_report.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include <fmt/format.h>

#include "model/data/error.h"
#include "model/generate/steering.h"

namespace motion::eval {
namespace {

constexpr double kDeg = M_PI / 180;
constexpr double kNever = std::numeric_limits<double>::infinity();

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? std::nan("") : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Median and largest (never: null).
nlohmann::json summary(const std::vector<double>& v) {
  const auto worst = std::max_element(v.begin(), v.end());
  auto finite = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  return {{"median", finite(median(v))}, {"worst", finite(*worst)}};
}

// One command's run: every session's root heading (radians, integrated) and planar position
// (metres) at every frame, the command given at frame `at`.
struct Trace {
  std::vector<std::vector<double>> heading, x, z;
};

Trace run(const Generator& g, std::vector<SessionState> states, int at, int frames,
          const std::function<void(SessionState&, double facing)>& command) {
  const double unit = g.info().unit_metres;
  const int half = static_cast<int>(std::lround(g.info().fps / 2));
  Trace t;
  t.heading.resize(states.size());
  t.x.resize(states.size());
  t.z.resize(states.size());
  std::vector<SessionState*> batch;
  for (SessionState& s : states) batch.push_back(&s);
  std::vector<std::vector<float>> out;
  for (int f = 0; f < frames; ++f) {
    if (f == at)
      for (size_t i = 0; i < states.size(); ++i) {
        double mean = 0;  // the facing now: the mean of the last second
        for (int k = f - 2 * half; k < f; ++k) mean += t.heading[i][k];
        command(states[i], mean / (2 * half));
      }
    g.step(batch, out);
    for (size_t i = 0; i < states.size(); ++i) {
      t.heading[i].push_back(states[i].heading);
      t.x[i].push_back(states[i].position[0] * unit);
      t.z[i].push_back(states[i].position[1] * unit);
    }
  }
  return t;
}

// Distance from p to the segment a-b.
double segment_distance(const std::array<double, 2>& p, const std::array<double, 2>& a, const std::array<double, 2>& b) {
  const double dx = b[0] - a[0], dz = b[1] - a[1], len2 = dx * dx + dz * dz;
  const double u = len2 > 0 ? std::clamp(((p[0] - a[0]) * dx + (p[1] - a[1]) * dz) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(p[0] - a[0] - u * dx, p[1] - a[1] - u * dz);
}

nlohmann::json path_row(const Generator& g, const std::vector<SessionState>& start, int at, const ControlReportConfig& c) {
  const ModelInfo& info = g.info();
  const auto known = info.control->gait_speed.find(c.label);
  const double speed = known != info.control->gait_speed.end() ? known->second
                                                                : 0.5 * (info.control->speed_min + info.control->speed_max);
  double length = 0;
  std::array<double, 2> from{0, 0};
  for (const auto& w : c.path_m) length += std::hypot(w[0] - from[0], w[1] - from[1]), from = w;
  const double planned = length / speed, fps = info.fps, unit = info.unit_metres;
  std::vector<std::vector<std::array<double, 2>>> lines(start.size());  // start, then the waypoints (m)
  size_t next = 0;
  const Trace t = run(g, start, at, at + static_cast<int>(std::lround((1.5 * planned + 5) * fps)),
                      [&](SessionState& s, double facing) {
                        const double x = s.position[0] * unit, z = s.position[1] * unit;
                        // Forward is (sin, cos) of the facing in (x, z), left a quarter turn on.
                        const double fx = std::sin(facing), fz = std::cos(facing);
                        auto& line = lines[next++];
                        line = {{x, z}};
                        s.control.path.clear();
                        for (const auto& w : c.path_m) {
                          line.push_back({x + w[0] * fx + w[1] * fz, z + w[0] * fz - w[1] * fx});
                          s.control.path.push_back({line.back()[0], line.back()[1], speed});
                        }
                      });
  std::vector<double> distance, arrival, error;
  for (size_t i = 0; i < start.size(); ++i) {
    const auto& line = lines[i];
    double sum = 0, arrived = kNever;
    int n = 0;
    for (size_t f = at; f < t.x[i].size() && arrived == kNever; ++f) {
      const std::array<double, 2> p{t.x[i][f], t.z[i][f]};
      double d = kNever;
      for (size_t k = 1; k < line.size(); ++k) d = std::min(d, segment_distance(p, line[k - 1], line[k]));
      sum += d, ++n;
      if (std::hypot(p[0] - line.back()[0], p[1] - line.back()[1]) <= kWaypointReachedMetres) arrived = (f + 1 - at) / fps;
    }
    distance.push_back(sum / std::max(n, 1));
    arrival.push_back(arrived);
    error.push_back(std::abs(arrived / planned - 1));
  }
  nlohmann::json waypoints = nlohmann::json::array();
  for (const auto& w : c.path_m) waypoints.push_back({w[0], w[1]});
  return {{"waypoints_m", waypoints}, {"speed_mps", speed}, {"length_m", length}, {"planned_s", planned},
          {"mean_distance_m", summary(distance)}, {"arrival_s", summary(arrival)}, {"arrival_error", summary(error)}};
}

}  // namespace

void ControlReportConfig::validate() const {
  if (sessions < 1 || sessions > 256) throw InvalidArgument("control report: sessions must be in [1, 256]");
  if (!(settle_s >= 1 && settle_s <= 600)) throw InvalidArgument("control report: settle_s must be in [1, 600]");
  if (!(hold_s >= 3 && hold_s <= 600)) throw InvalidArgument("control report: hold_s must be in [3, 600]");
  for (double t : turns_deg)
    if (!(std::abs(t) <= 180)) throw InvalidArgument("control report: turns must be within [-180, 180] degrees");
  for (double f : speed_fractions)
    if (!(f >= 0 && f <= 1)) throw InvalidArgument("control report: speed fractions must be within [0, 1]");
  std::array<double, 2> from{0, 0};
  for (const auto& w : path_m) {
    if (!(std::hypot(w[0] - from[0], w[1] - from[1]) >= 1 && std::abs(w[0]) <= 1000 && std::abs(w[1]) <= 1000))
      throw InvalidArgument("control report: each path leg must be 1 m to 1 km long");
    from = w;
  }
}

nlohmann::json control_report(const Generator& g, const ControlReportConfig& c) {
  c.validate();
  const ModelInfo& info = g.info();
  if (!info.control) throw InvalidArgument("model " + info.version + " takes no control (model.control is off)");
  std::vector<size_t> trials;
  for (size_t i = 0; i < info.seed_trials.size(); ++i)
    if (info.seed_trial_labels[i] == c.label) trials.push_back(i);
  if (trials.empty()) throw InvalidArgument("model " + info.version + " has no seed trial labelled '" + c.label + "'");
  std::vector<SessionState> start;
  for (int i = 0; i < c.sessions; ++i) {
    Seed seed;
    seed.kind = Seed::Kind::kDataset;
    const size_t t = trials[i % trials.size()];
    seed.trial = info.seed_trials[t];
    seed.frame = std::min(info.seed_trial_frames[t] - 1, 10 + 7 * (i / static_cast<int>(trials.size())));
    start.push_back(g.start(seed, c.seed + i, 1.0f, info.default_style, OutputFormat::kFeatures));
  }
  const double fps = info.fps;
  const int at = static_cast<int>(std::lround(c.settle_s * fps)), frames = at + static_cast<int>(std::lround(c.hold_s * fps));
  const int second = static_cast<int>(std::lround(fps));
  nlohmann::json report = {{"model", info.version}, {"label", c.label}, {"sessions", c.sessions},
                           {"settle_s", c.settle_s}, {"hold_s", c.hold_s},
                           {"range", {{"speed_mps", {info.control->speed_min, info.control->speed_max}},
                                      {"max_turn_rate_deg_s", info.control->max_turn_rate / kDeg}}}};
  for (double turn : c.turns_deg) {
    std::vector<double> targets(c.sessions);
    int next = 0;
    const Trace t = run(g, start, at, frames, [&](SessionState& s, double facing) {
      targets[next++] = facing + turn * kDeg;
      s.control.heading = targets[next - 1];
    });
    std::vector<double> reach, overshoot, steady, at_2_5;
    for (int i = 0; i < c.sessions; ++i) {
      // The facing's signed error at frame f (1 s mean), positive past the target.
      auto error = [&](int f) {
        double mean = 0;
        for (int k = f - second / 2; k < f + second / 2; ++k) mean += t.heading[i][k];
        const double e = std::remainder(mean / (second - second % 2) - targets[i], 2 * M_PI) / kDeg;
        return turn < 0 ? -e : e;
      };
      double first = kNever, most = 0, tail = 0;
      int tail_n = 0;
      for (int f = at; f + second / 2 < frames; ++f) {
        const double e = error(f);
        if (first == kNever && std::abs(e) <= 10) first = (f - at) / fps;
        if (first != kNever) most = std::max(most, e);
        if (f >= frames - second / 2 - 2 * second) tail += std::abs(e), ++tail_n;
      }
      reach.push_back(first);
      overshoot.push_back(most);
      steady.push_back(tail / std::max(tail_n, 1));
      const int probe = at + static_cast<int>(std::lround(2.5 * fps));
      at_2_5.push_back(probe + second / 2 < frames && std::abs(error(probe)) <= 10 ? 1 : 0);
    }
    double share = 0;
    for (double v : at_2_5) share += v / at_2_5.size();
    report["turns"].push_back({{"turn_deg", turn}, {"time_to_10deg_s", summary(reach)},
                               {"overshoot_deg", summary(overshoot)}, {"steady_error_deg", summary(steady)},
                               {"within_10deg_at_2_5s", share}});
  }
  for (double fraction : c.speed_fractions) {
    const double target = info.control->speed_min + fraction * (info.control->speed_max - info.control->speed_min);
    const Trace t = run(g, start, at, frames, [&](SessionState& s, double) { s.control.speed = target; });
    std::vector<double> ratio, reach;
    for (int i = 0; i < c.sessions; ++i) {
      // Ground speed over [a, b): the path through its points every half second.
      auto speed = [&](int a, int b) {
        double d = 0;
        for (int f = a; f + second / 2 <= b; f += second / 2)
          d += std::hypot(t.x[i][f + second / 2] - t.x[i][f], t.z[i][f + second / 2] - t.z[i][f]);
        return d / ((b - a) / fps);
      };
      ratio.push_back(speed(frames - 1 - 3 * second, frames - 1) / target);
      double first = kNever;
      for (int f = at; f + second < frames && first == kNever; ++f)
        if (std::abs(speed(f, f + second) / target - 1) <= 0.1) first = (f - at) / fps;
      reach.push_back(first);
    }
    std::vector<double> error;
    for (double r : ratio) error.push_back(std::abs(r - 1));
    report["speeds"].push_back({{"command_mps", target}, {"steady_ratio_median", median(ratio)},
                                {"steady_error", summary(error)}, {"time_to_10pct_s", summary(reach)}});
  }
  if (!c.path_m.empty()) report["path"] = path_row(g, start, at, c);
  return report;
}

std::string control_report_markdown(const nlohmann::json& r) {
  auto num = [](const nlohmann::json& v, const char* f) {
    return v.is_null() ? std::string("never") : fmt::format(fmt::runtime(f), v.get<double>());
  };
  std::string md = fmt::format("# Control: {} ({} sessions from {} seeds, command after {} s, held {} s)\n\n",
                               r.at("model").get<std::string>(), r.at("sessions").get<int>(),
                               r.at("label").get<std::string>(), r.at("settle_s").get<double>(), r.at("hold_s").get<double>());
  md += "| turn (deg) | time to within 10 deg (s), median / worst | overshoot (deg) | steady error (deg) | within 10 deg at 2.5 s |\n"
        "|---|---|---|---|---|\n";
  for (const auto& t : r.at("turns"))
    md += fmt::format("| {:+.0f} | {} / {} | {} / {} | {} / {} | {:.0f}% |\n", t.at("turn_deg").get<double>(),
                      num(t["time_to_10deg_s"]["median"], "{:.2f}"), num(t["time_to_10deg_s"]["worst"], "{:.2f}"),
                      num(t["overshoot_deg"]["median"], "{:.1f}"), num(t["overshoot_deg"]["worst"], "{:.1f}"),
                      num(t["steady_error_deg"]["median"], "{:.1f}"), num(t["steady_error_deg"]["worst"], "{:.1f}"),
                      100 * t.at("within_10deg_at_2_5s").get<double>());
  md += "\n| speed command (m/s) | steady speed / command, median | steady error, worst | time to within 10% (s), median / worst |\n"
        "|---|---|---|---|\n";
  for (const auto& s : r.at("speeds"))
    md += fmt::format("| {:.2f} | {:.2f} | {:.0f}% | {} / {} |\n", s.at("command_mps").get<double>(),
                      s.at("steady_ratio_median").get<double>(), 100 * s["steady_error"]["worst"].get<double>(),
                      num(s["time_to_10pct_s"]["median"], "{:.2f}"), num(s["time_to_10pct_s"]["worst"], "{:.2f}"));
  if (r.contains("path")) {
    const auto& p = r["path"];
    md += fmt::format("\n| path ({} waypoints, {:.1f} m at {:.2f} m/s: {:.1f} s) | median | worst |\n|---|---|---|\n",
                      p["waypoints_m"].size(), p["length_m"].get<double>(), p["speed_mps"].get<double>(),
                      p["planned_s"].get<double>());
    md += fmt::format("| mean distance from the path (m) | {} | {} |\n", num(p["mean_distance_m"]["median"], "{:.2f}"),
                      num(p["mean_distance_m"]["worst"], "{:.2f}"));
    md += fmt::format("| arrival at the last waypoint (s) | {} | {} |\n", num(p["arrival_s"]["median"], "{:.1f}"),
                      num(p["arrival_s"]["worst"], "{:.1f}"));
    auto percent = [](const nlohmann::json& v) {
      return v.is_null() ? std::string("never") : fmt::format("{:.0f}%", 100 * v.get<double>());
    };
    md += fmt::format("| arrival against the plan | {} | {} |\n", percent(p["arrival_error"]["median"]),
                      percent(p["arrival_error"]["worst"]));
  }
  return md;
}

}  // namespace motion::eval
