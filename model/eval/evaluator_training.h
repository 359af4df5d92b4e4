#pragma once
// Trains the feature network as an action classifier on labelled clips of joint positions.
#include <cstdint>
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/eval/feature_network.h"

namespace motion::eval {

struct EvaluatorTrainingConfig {
  int steps = 3000;
  int batch = 64;
  double learning_rate = 1e-3;
  uint64_t seed = 1;
  int eval_every = 250;  // steps between test-accuracy reports
};

struct LabelledClip {
  PositionClip clip;
  int label = 0;  // index into FeatureNetworkConfig::labels
};

struct ClassifierReport {
  double accuracy = 0;                       // over all test windows
  double balanced_accuracy = 0;              // mean per-label recall over labels with windows
  std::vector<std::vector<int>> confusion;   // [true label][predicted label]
  std::vector<int> windows_per_label;
};

// Counts predictions of `net` on labelled windows.
ClassifierReport classify_report(const FeatureNetwork& net, const WindowSet& windows);

// Events: {"event":"progress","step","steps","loss"} every few steps and
// {"event":"eval","step","test_accuracy","balanced_accuracy"} every eval_every steps (not the last).
using ProgressFn = std::function<void(const nlohmann::json&)>;

// Adam on cross-entropy; each batch item draws a label uniformly, then a clip of that label
// (weighted by its length) and a random window start, so rare labels (run: 12 short trials)
// weigh as much as common ones (climb). Returns the report on `test` after the last step.
ClassifierReport train_evaluator(FeatureNetwork& net, const std::vector<LabelledClip>& train,
                                 const WindowSet& test, const EvaluatorTrainingConfig& config,
                                 const ProgressFn& progress);

}  // namespace motion::eval
