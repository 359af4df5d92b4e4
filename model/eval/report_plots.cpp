// The evaluation v2 report's PNG plots (motion_report.h), drawn with model/data/plot.
#include <array>
#include <cmath>

#include "model/data/plot.h"
#include "model/eval/motion_report.h"

namespace motion::eval {

void write_report_plots(const nlohmann::json& report, const std::string& dir) {
  nlohmann::json r = report;  // operator[] of a missing key: null, not undefined behaviour
  auto number = [](const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; };
  const std::vector<std::string> shown = {"hover_m",        "contact_fraction", "skating_mps",   "jerk_mps3",
                                          "acceleration_mps2", "root_speed_mps", "straightness", "net_turn_dps",
                                          "step_hz",        "anti_phase_share", "hand_shoulder_m", "lean_deg",
                                          "hip_height_m"};
  std::vector<IntervalRow> rows;
  for (auto it = r["per_label"].begin(); it != r["per_label"].end(); ++it)
    for (const std::string& k : shown) {
      nlohmann::json& g = (*it)["generated"][k];
      nlohmann::json& re = (*it)["real"][k];
      rows.push_back({it.key() + " " + k, number(g["mean"]), number(g["min"]), number(g["max"]), number(re["median"]),
                      number(re["min"]), number(re["max"])});
    }
  write_interval_chart(dir + "/metrics.png",
                       "generated (mean, min-max over rollouts) vs real (median, min-max over clips)", rows);

  const std::vector<std::pair<std::string, std::string>> series = {{"foot_m", "lowest foot point above ground (m)"},
                                                                   {"hand_shoulder_m", "hand - shoulder height (m)"},
                                                                   {"lean_deg", "forward lean (deg)"},
                                                                   {"hip_height_m", "hip height (m)"},
                                                                   {"heading_deg", "heading change (deg)"}};
  const std::array<unsigned char, 3> palette[] = {{31, 119, 180}, {214, 39, 40},  {44, 160, 44},  {148, 103, 189},
                                                  {255, 127, 14}, {140, 86, 75},  {227, 119, 194}, {23, 190, 207}};
  std::vector<LinePlot> plots;
  for (const auto& [key, title] : series)
    for (const nlohmann::json& label : r["labels"]) {
      LinePlot p{label.get<std::string>() + ": " + title, "rollout time (s)", "", {}, {}};
      int n = 0;
      for (nlohmann::json& roll : r["time_series"]["rollouts"]) {
        if (roll["label"] != label) continue;
        PlotSeries s{roll.value("trial", ""), {}, {}, palette[n++ % 8]};
        for (size_t i = 0; i < roll[key].size(); ++i) s.x.push_back(i + 0.5), s.y.push_back(number(roll[key][i]));
        p.series.push_back(std::move(s));
      }
      nlohmann::json& range = r["per_label"][label.get<std::string>()]["real_range"][key];
      if (key != "heading_deg" && range.is_array())
        p.bands.push_back({"real 5-95%", number(range[0]), number(range[1]), {200, 200, 200}});
      plots.push_back(std::move(p));
    }
  write_line_plots(dir + "/time.png", plots, static_cast<int>(r["labels"].size()));

  // crowd.png: the crowd's sessions (one seed pose, rng seeds 100-107) over 4 s, per label.
  std::vector<LinePlot> crowd;
  for (const nlohmann::json& label : r["labels"]) {
    nlohmann::json& cs = r["per_label"][label.get<std::string>()]["variety"]["crowd_series"];
    if (!cs.is_object()) continue;
    for (const auto& [key, title] : {std::pair{"left_foot_m", "left foot above ground (m)"},
                                     std::pair{"pelvis_m", "pelvis height (m)"}}) {
      LinePlot p{label.get<std::string>() + ": crowd of 8 from one pose, " + title, "rollout time (s)", "", {}, {}};
      int n = 0;
      for (nlohmann::json& session : cs[key]) {
        PlotSeries s{"rng " + std::to_string(100 + n), {}, {}, palette[n % 8]};
        ++n;
        for (size_t i = 0; i < session.size(); ++i)
          s.x.push_back(number(cs["from_s"]) + i / number(cs["fps"])), s.y.push_back(number(session[i]));
        p.series.push_back(std::move(s));
      }
      crowd.push_back(std::move(p));
    }
  }
  if (!crowd.empty()) write_line_plots(dir + "/crowd.png", crowd, 2);
}

}  // namespace motion::eval
