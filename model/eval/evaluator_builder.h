#pragma once
// Builds a versioned evaluator directory: loads the labelled data, trains the feature network,
// measures it on the test split and writes weights.pt + manifest.json.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/dataset.h"
#include "model/eval/evaluator_training.h"

namespace motion::eval {

struct EvaluatorBuildConfig {
  std::string data_root;     // folder holding index.tsv
  std::string out_dir;
  std::string version = "evaluator-v1";
  std::string release = "mb";
  std::vector<std::string> labels = {"walk", "run", "climb", "dance", "basketball", "swordplay"};
  double fps = 30;
  int window = 32;
  int test_stride = 8;       // frames between test windows
  DatasetConfig split;       // only its split knobs: a model's [data] table (load_labelled_data)
  EvaluatorTrainingConfig training;
};

// Returns the manifest it wrote. Throws InvalidArgument / NotFound / ParseError.
nlohmann::json build_evaluator(const EvaluatorBuildConfig& config, const ProgressFn& progress);

// Test windows (every clip, starts every `stride` frames) labelled by index into `labels`;
// clips whose label is not in the list are skipped.
WindowSet labelled_windows(const std::vector<PositionClip>& clips, const std::vector<std::string>& labels,
                           int length, int stride, const WindowFrame& frame);

}  // namespace motion::eval
