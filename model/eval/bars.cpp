#include "model/eval/bars.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "model/data/error.h"
#include "model/data/toml_file.h"

namespace motion::eval {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<std::pair<const char*, BarTest>> kTests = {
    {"max_ratio", BarTest::kMaxRatio},       {"min_ratio", BarTest::kMinRatio},
    {"within_ratio", BarTest::kWithinRatio}, {"ratio_between", BarTest::kRatioBetween},
    {"within_abs", BarTest::kWithinAbs},     {"max_abs_each", BarTest::kMaxAbsEach},
    {"min_each", BarTest::kMinEach},         {"max_each", BarTest::kMaxEach},
    {"min_mean", BarTest::kMinMean},         {"inside_real_range", BarTest::kInsideRealRange},
    {"max_floor_ratio", BarTest::kMaxFloorRatio}, {"below_copy", BarTest::kBelowCopy}};

double as_number(const json& j) { return j.is_number() ? j.get<double>() : kNaN; }

void check_only(const json& table, std::initializer_list<const char*> keys, const std::string& where) {
  for (auto it = table.begin(); it != table.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known |= it.key() == k;
    if (!known) throw InvalidArgument(where + ": unknown key '" + it.key() + "'");
  }
}

// One label's check of a per-label bar.
// `per` is a copy: operator[] of a missing key gives null instead of undefined behaviour.
BarResult check_label(const Bar& bar, const std::string& label, json per) {
  BarResult r{bar.name, label, kNaN, kNaN, bar.value, false, ""};
  const char* source = bar.raw ? "raw" : bar.alone ? "alone" : "generated";
  if (bar.test == BarTest::kInsideRealRange) {
    json& range = per["real_range"];
    if (!range.contains(bar.metric)) return r.detail = "no real range of " + bar.metric, r;
    const double lo = as_number(range[bar.metric][0]), hi = as_number(range[bar.metric][1]);
    r.pass = std::isfinite(lo) && std::isfinite(hi);
    r.real = lo, r.threshold = hi;
    std::string worst;
    double worst_out = -INFINITY;  // the window nearest the range's edge, inside or out
    for (json& w : per[bar.alone ? "alone_posture_windows" : "posture_windows"]) {
      const double v = as_number(w[bar.metric]["mean"]);
      const double out = !std::isfinite(v) ? INFINITY : std::max(lo - v, v - hi);
      if (out > worst_out) worst_out = out, worst = w["name"].get<std::string>(), r.measured = v;
      r.pass = r.pass && out <= 0;
    }
    r.detail = fmt::format("every window inside [{:.3g}, {:.3g}]; worst window {}", lo, hi, worst);
    return r;
  }
  if (!per.contains(source) || !per[source].contains(bar.metric))
    return r.detail = std::string("no ") + source + " " + bar.metric + " in the report", r;
  json& g = per[source][bar.metric];
  // The real floor's median clip: real clips differ in subject and terrain (an uneven-terrain walk
  // hovers 30 cm above the floor), and one odd clip should not move the bar.
  const double mean = as_number(g["mean"]), real = as_number(per["real"][bar.metric]["median"]);
  r.real = real;
  // Every rollout: `score` is what must stay <= bar.value (|x|, x, or -x for a lower bound);
  // the measured figure is the worst rollout's.
  auto each = [&](auto&& score, const char* how) {
    r.pass = !g["values"].empty();
    double worst = -INFINITY;
    for (const json& v : g["values"]) {
      const double s = std::isfinite(as_number(v)) ? score(as_number(v)) : INFINITY;
      if (s > worst) worst = s, r.measured = as_number(v);
    }
    r.pass = r.pass && worst <= score(bar.value);
    r.detail = fmt::format("every rollout {} {:.4g} ({} rollouts)", how, bar.value, g["values"].size());
  };
  switch (bar.test) {
    case BarTest::kMaxRatio:
    case BarTest::kMinRatio:
    case BarTest::kWithinRatio:
    case BarTest::kRatioBetween: {
      r.measured = mean / real;
      const bool ok = std::isfinite(r.measured) && real != 0;
      r.pass = ok && (bar.test == BarTest::kMaxRatio       ? r.measured <= bar.value
                      : bar.test == BarTest::kMinRatio     ? r.measured >= bar.value
                      : bar.test == BarTest::kRatioBetween ? r.measured >= bar.value && r.measured <= bar.max
                                                           : std::abs(r.measured - 1) <= bar.value);
      r.detail = fmt::format("{} {:.4g} / real {:.4g}", source, mean, real);
      if (bar.test == BarTest::kRatioBetween) r.detail += fmt::format(", within [{:.4g}, {:.4g}]", bar.value, bar.max);
      break;
    }
    case BarTest::kWithinAbs:
      r.measured = mean - real;
      r.pass = std::isfinite(r.measured) && std::abs(r.measured) <= bar.value;
      r.detail = fmt::format("{} {:.4g} - real {:.4g}", source, mean, real);
      break;
    case BarTest::kMaxAbsEach: each([](double x) { return std::abs(x); }, "|x| <="); break;
    case BarTest::kMinEach: each([](double x) { return -x; }, ">="); break;
    case BarTest::kMaxEach: each([](double x) { return x; }, "<="); break;
    case BarTest::kMinMean:
      r.measured = mean;
      r.pass = std::isfinite(mean) && mean >= bar.value;
      r.detail = fmt::format("mean over rollouts >= {:.4g} (real {:.4g})", bar.value, real);
      break;
    default: break;
  }
  return r;
}

}  // namespace

const std::vector<std::string>& variety_metric_names() {
  static const std::vector<std::string> names = {"crowd_m", "self_repeat_m", "novelty_m", "noise_gap_m",
                                                 "filter_change_ratio"};
  return names;
}

Bars read_bars(const std::string& path) {
  const json j = read_toml_file(path);
  check_only(j, {"rollouts", "bar"}, path);
  Bars b;
  try {
    if (j.contains("rollouts")) {
      const json& r = j["rollouts"];
      check_only(r, {"count", "seconds", "noise", "split", "labels"}, path + ": [rollouts]");
      b.rollouts.labels = r.value("labels", b.rollouts.labels);
      b.rollouts.rollouts = r.value("count", b.rollouts.rollouts);
      b.rollouts.seconds = r.value("seconds", b.rollouts.seconds);
      b.rollouts.noise = r.value("noise", b.rollouts.noise);
      b.rollouts.split = r.value("split", b.rollouts.split);
    }
    b.rollouts.validate();
    // A bar judges held-out motion; train seeds are only for tuning (motion_report.cpp).
    if (b.rollouts.split == "train") throw InvalidArgument("[rollouts] split must be validation or test, got 'train'");
    int i = 0;
    for (const json& e : j.value("bar", json::array())) {
      const std::string where = fmt::format("{}: bar {}", path, ++i);
      check_only(e, {"name", "metric", "test", "value", "max", "raw", "alone"}, where);
      Bar bar;
      bar.name = e.at("name").get<std::string>();
      bar.metric = e.value("metric", "");
      const std::string test = e.at("test").get<std::string>();
      bool found = false;
      for (const auto& [name, t] : kTests)
        if (test == name) bar.test = t, found = true;
      if (!found) throw InvalidArgument(where + " (" + bar.name + "): unknown test '" + test + "'");
      bar.value = e.value("value", 0.0);
      bar.raw = e.value("raw", false);
      bar.alone = e.value("alone", false);
      bar.max = e.value("max", 0.0);
      if (bar.raw && bar.alone) throw InvalidArgument(where + " (" + bar.name + "): raw and alone are two rollout sets; give one");
      if (bar.test == BarTest::kRatioBetween && !(bar.max > bar.value))
        throw InvalidArgument(where + " (" + bar.name + "): ratio_between needs max > value");
      const bool whole = bar.test == BarTest::kMaxFloorRatio || bar.test == BarTest::kBelowCopy;
      if (!whole && bar.metric.empty()) throw InvalidArgument(where + " (" + bar.name + "): needs a metric");
      const auto known = [&](const std::vector<std::string>& names) {
        return std::find(names.begin(), names.end(), bar.metric) != names.end();
      };
      if (!whole && bar.test != BarTest::kInsideRealRange && !known(metric_names()) && !known(variety_metric_names()))
        throw InvalidArgument(where + " (" + bar.name + "): unknown metric '" + bar.metric + "'");
      b.bars.push_back(bar);
    }
  } catch (const json::exception& e) {
    throw InvalidArgument(path + ": " + e.what());
  }
  if (b.bars.empty()) throw InvalidArgument(path + ": no [[bar]] entries");
  return b;
}

std::vector<BarResult> check_bars(const json& given, const std::vector<Bar>& bars) {
  json report = given;  // operator[] of a missing key: null, not undefined behaviour
  std::vector<BarResult> out;
  for (const Bar& bar : bars) {
    if (bar.test == BarTest::kMaxFloorRatio) {
      BarResult r{bar.name, "", kNaN, kNaN, bar.value, false, ""};
      json& d = report["distribution"];
      if (!d.contains("points") || d["points"].empty()) {
        r.detail = d.value("missing", std::string("no distribution points"));
      } else {
        json& last = d["points"].back();
        r.real = as_number(d["floor_fid"]);
        r.measured = as_number(last["fid"]) / r.real;
        r.pass = std::isfinite(r.measured) && r.measured <= bar.value;
        r.detail = fmt::format("FID at {:.0f} s {:.4g} / real train-vs-{} floor {:.4g}", as_number(last["at_s"]),
                               as_number(last["fid"]), report.value("split", ""), r.real);
      }
      out.push_back(r);
      continue;
    }
    if (bar.test == BarTest::kBelowCopy) {
      BarResult r{bar.name, "", kNaN, kNaN, 1, false, ""};
      json& o = report["one_step"];
      if (o.contains("missing")) {
        r.detail = o["missing"].get<std::string>();
      } else {
        r.measured = as_number(o["loss"]);
        r.real = as_number(o["copy_baseline"]);
        r.pass = r.measured < r.real;
        r.detail = fmt::format("one-step loss on the {} split below copying the pose", o.value("split", ""));
      }
      out.push_back(r);
      continue;
    }
    for (auto it = report["per_label"].begin(); it != report["per_label"].end(); ++it)
      out.push_back(check_label(bar, it.key(), *it));
  }
  return out;
}

std::string bars_markdown(const std::vector<BarResult>& results) {
  std::string md = "| bar | label | measured | real | bar value | result | how |\n|---|---|---|---|---|---|---|\n";
  int failed = 0;
  for (const BarResult& r : results) {
    failed += !r.pass;
    md += fmt::format("| {} | {} | {:.4g} | {:.4g} | {:.4g} | {} | {} |\n", r.bar, r.label.empty() ? "all" : r.label,
                      r.measured, r.real, r.threshold, r.pass ? "pass" : "**FAIL**", r.detail);
  }
  md += fmt::format("\n{} of {} bars pass.\n", results.size() - failed, results.size());
  return md;
}

}  // namespace motion::eval
