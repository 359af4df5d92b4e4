#pragma once
// Bars: pass/fail thresholds on an evaluation v2 report (motion_report.h), read from TOML
// (models/bars.toml) and checked by `motion-eval gate`. A bar names a metric, a test and a value;
// it is checked per label against that label's real floor.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/eval/motion_report.h"

namespace motion::eval {

enum class BarTest {
  kMaxRatio,         // generated mean / real median <= value
  kMinRatio,         // generated mean / real median >= value
  kWithinRatio,      // |generated mean / real median - 1| <= value
  kRatioBetween,     // value <= generated mean / real median <= max (two-sided, not symmetric)
  kWithinAbs,        // |generated mean - real median| <= value (shares, e.g. airborne frames)
  kMaxAbsEach,       // every rollout's |metric| <= value
  kMinEach,          // every rollout's metric >= value
  kMaxEach,          // every rollout's metric <= value
  kMinMean,          // generated mean >= value
  kInsideRealRange,  // every posture window's mean over rollouts inside the real 5-95% range
  kMaxFloorRatio,    // FID at the last time point / the real train-vs-split floor <= value
  kBelowCopy,        // one-step loss below the copy-the-pose baseline
};

struct Bar {
  std::string name, metric;
  BarTest test = BarTest::kMaxRatio;
  double value = 0;
  bool raw = false;    // measure the rollouts without the joint-limit clamp
  bool alone = false;  // measure the network alone: no filters, the joint clamp on
  double max = 0;      // the upper bound of ratio_between
};
// The variety figures (variety.h) a bar may name beside metric_names().
const std::vector<std::string>& variety_metric_names();

struct Bars {
  ReportConfig rollouts;  // what the gate rolls out: [rollouts] count, seconds, noise
  std::vector<Bar> bars;
};
// Throws NotFound for a missing file, ParseError / InvalidArgument naming the file, the bar and
// the key for anything malformed or unknown.
Bars read_bars(const std::string& path);

struct BarResult {
  std::string bar, label;  // label empty for bars of the whole model (FID, one-step)
  double measured = 0, real = 0, threshold = 0;
  bool pass = false;
  std::string detail;      // how it was compared, or why it could not be measured
};
std::vector<BarResult> check_bars(const nlohmann::json& report, const std::vector<Bar>& bars);
// A Markdown table of the results, the failures named.
std::string bars_markdown(const std::vector<BarResult>& results);

}  // namespace motion::eval
