#pragma once
// Evaluation v2's report: continuous rollouts from seeds of one split, measured with
// motion_metrics the way a user's engine sees them, beside the real floor of held-out clips, and
// the feature network's FID on windows taken late into the rollouts. `motion-eval report` writes
// it; `motion-eval gate` checks it against a bars file (bars.h).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/eval/evaluator_training.h"
#include "model/eval/motion_metrics.h"
#include "model/eval/variety.h"
#include "model/generate/engine.h"

namespace motion::eval {

class FeatureNetwork;

struct ReportConfig {
  std::string split = "test";    // validation | test: where the rollout seeds come from
  double seconds = 300;          // length of each rollout
  int rollouts = 16;             // split evenly over the labels
  std::vector<std::string> labels;  // of the model's labels, those rolled out (empty: all)
  float noise = 1;               // latent noise scale
  uint64_t seed = 1;             // of the sessions' noise and the floor's sampling
  bool raw = true;               // also roll out without the joint-limit clamp (health bars)
  bool filters = true;           // the model's filters (motion_filters.h) on; off: the raw network
  Engine engine = Engine::kNative;  // what the server runs; torch for training-time checks
  bool network_alone = true;     // also roll out the network alone: no filters, the joint clamp on
  bool variety = true;           // crowds, self-repeat, novelty, noise (variety.h)
  VarietyOptions variety_options;
  double distribution_span_s = 4;  // FID windows start within this span before each time point
  int distribution_stride = 4;   // frames between those window starts
  MetricOptions metrics;
  void validate() const;         // InvalidArgument naming the field
  // A short report for tests and smoke runs: 4 rollouts of 20 s.
  static ReportConfig quick();
};

// `data_root` replaces the manifest's data root when not empty; `evaluator` may be null (or of
// another skeleton), then the distribution part says why it is missing. Throws InvalidArgument /
// NotFound / ParseError naming what is wrong (a validation split the model was trained without).
nlohmann::json build_report(const std::string& model_dir, const std::string& data_root,
                            const FeatureNetwork* evaluator, const ReportConfig& config,
                            const ProgressFn& progress);

// The report as Markdown: one table per label, generated beside the real floor, then posture
// windows, distribution and health.
std::string report_markdown(const nlohmann::json& report);

// metrics.png (each metric, generated against real, per label), time.png (posture, foot
// height and heading against rollout time, with the real 5-95% band) and, with variety, crowd.png
// (the crowd's sessions' left-foot and pelvis heights over 4 s).
void write_report_plots(const nlohmann::json& report, const std::string& dir);

}  // namespace motion::eval
