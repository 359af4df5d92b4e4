// The evaluation report as Markdown (motion_report.h).
#include <cmath>

#include <fmt/format.h>

#include "model/eval/bars.h"
#include "model/eval/motion_report.h"

namespace motion::eval {
namespace {

// "centre [min, max]"; the real floor's centre is the median clip (real clips differ in subject
// and terrain, one odd clip should not move the floor), the rollouts' the mean.
std::string cell(nlohmann::json& s, int digits, const char* centre = "mean") {
  if (!s.is_object() || !s[centre].is_number()) return "-";
  const double m = s[centre], lo = s["min"].is_number() ? s["min"].get<double>() : m,
               hi = s["max"].is_number() ? s["max"].get<double>() : m;
  return fmt::format("{:.{}f} [{:.{}f}, {:.{}f}]", m, digits, lo, digits, hi, digits);
}

}  // namespace

std::string report_markdown(const nlohmann::json& report) {
  nlohmann::json r = report;  // operator[] of a missing key: null, not undefined behaviour
  std::string md = fmt::format(
      "# Evaluation: {} ({}, {} engine)\n\n{} rollouts of {:.0f} s from {} seeds, noise {}, {} fps; real floor: held-out "
      "clips (validation and test). Cells: mean [min, max] over rollouts; real: median [min, max] over clips. Raw: the same rollouts "
      "without the joint-limit clamp; alone: the network without its filters. Variety figures (crowd, self-repeat, "
      "novelty, noise gap) in metres, per pair or rollout. Chosen on: {}.\n",
      r.value("version", ""), r.value("variant", ""), r.value("engine", ""), r.value("rollouts", 0),
      r.value("seconds", 0.0), r.value("split", ""), r.value("noise", 0.0), r.value("fps", 0.0),
      r.value("chosen_on", "unrecorded"));
  for (auto it = r["per_label"].begin(); it != r["per_label"].end(); ++it) {
    nlohmann::json& p = *it;
    md += fmt::format("\n## {} ({} real clips)\n\n| metric | generated | raw | alone | real | generated / real median |\n"
                      "|---|---|---|---|---|---|\n", it.key(), p.value("real_clips", 0));
    std::vector<std::string> names = metric_names();
    if (p.contains("variety")) names.insert(names.end(), variety_metric_names().begin(), variety_metric_names().end());
    for (const std::string& k : names) {
      nlohmann::json& g = p["generated"][k];
      nlohmann::json& re = p["real"][k];
      const double ratio = g["mean"].is_number() && re["median"].is_number() && re["median"].get<double>() != 0
                               ? g["mean"].get<double>() / re["median"].get<double>() : NAN;
      const auto of = [&](const char* set) { return p.contains(set) ? cell(p[set][k], 3) : std::string("-"); };
      md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", k, cell(g, 3), of("raw"), of("alone"), cell(re, 3, "median"),
                        std::isfinite(ratio) ? fmt::format("{:.2f}", ratio) : "-");
    }
    if (p.contains("variety")) {
      md += "\nCrowd (median, m) by noise:";
      for (auto n = p["variety"]["crowd_by_noise_m"].begin(); n != p["variety"]["crowd_by_noise_m"].end(); ++n)
        md += fmt::format(" {} -> {:.4f};", n.key(), n->is_number() ? n->get<double>() : NAN);
      md += "\n";
    }
    md += "\n| posture window | hand - shoulder (m) | forward lean (deg) | hip height (m) |\n|---|---|---|---|\n";
    for (nlohmann::json& w : p["posture_windows"])
      md += fmt::format("| {} | {} | {} | {} |\n", w.value("name", ""), cell(w["hand_shoulder_m"], 3),
                        cell(w["lean_deg"], 1), cell(w["hip_height_m"], 3));
    auto range = [&](const char* k, int d) {
      nlohmann::json& x = p["real_range"][k];
      return x.is_array() && x[0].is_number() ? fmt::format("{:.{}f} to {:.{}f}", x[0].get<double>(), d, x[1].get<double>(), d) : "-";
    };
    md += fmt::format("| real 5-95% | {} | {} | {} |\n", range("hand_shoulder_m", 3), range("lean_deg", 1),
                      range("hip_height_m", 3));
  }
  nlohmann::json& d = r["distribution"];
  md += "\n## Distribution (feature network, windows late into the rollouts)\n\n";
  if (d.contains("missing")) {
    md += "Not measured: " + d["missing"].get<std::string>() + ".\n";
  } else {
    md += fmt::format("Real floor (train windows vs {} windows): FID {:.3f} ({} windows).\n\n"
                      "| at | windows from | windows | FID | FID / floor | speed W1 (m/s) | classifier = seed label |\n"
                      "|---|---|---|---|---|---|---|\n", r.value("split", ""), d.value("floor_fid", 0.0),
                      d.value("floor_windows", 0));
    for (const nlohmann::json& pt : d["points"])
      md += fmt::format("| {:.0f} s | {:.1f}-{:.1f} s | {} | {:.3f} | {:.2f} | {:.3f} | {:.0f}% |\n", pt.value("at_s", 0.0),
                        pt.value("from_s", 0.0), pt.value("to_s", 0.0), pt.value("windows", 0), pt.value("fid", 0.0),
                        pt.value("fid", 0.0) / d.value("floor_fid", 1.0), pt.value("speed_w1_mps", 0.0),
                        100 * pt.value("label_match", 0.0));
  }
  nlohmann::json& o = r["one_step"];
  md += o.contains("missing") ? "\nOne-step loss: " + o["missing"].get<std::string>() + ".\n"
                              : fmt::format("\nOne-step loss ({} split): {:.4f}, copy baseline {:.4f}.\n",
                                            o.value("split", ""), o.value("loss", 0.0), o.value("copy_baseline", 0.0));
  return md;
}

}  // namespace motion::eval
