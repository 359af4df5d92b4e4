#pragma once
// A checkpoint is one directory: manifest.json (everything needed to interpret the weights),
// weights.pt (libtorch archive of the VAE and discriminator parameters) and, for resuming,
// trainer.pt (optimiser and RNG state). Written to a temporary sibling and renamed into place.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "model/data/dataset.h"
#include "model/net/model_config.h"
#include "model/train/train_config.h"

namespace motion {

inline constexpr int kManifestFormat = 1;
inline constexpr float kLimitMargin = 0.1f;

// A test-split clip stored in the manifest as a generation seed (raw features at the model fps).
struct SeedClip {
  std::string trial, label;
  FeatureClip clip;
};

// What manifest.json holds, parsed and validated.
struct ModelSpec {
  std::string dir;
  TrainConfig train;             // includes the model config and the data selection
  FeatureLayout layout;          // rebuilt from the stored skeleton, checked against the names
  Normalizer normalizer;
  std::vector<SeedClip> seeds;
  // Per-channel range of the normalised training frames (empty in manifests without "limits"):
  // the generator keeps every channel within it, widened by kLimitMargin of the range.
  std::vector<float> limit_min, limit_max;
  nlohmann::json manifest;       // the whole file (metrics, split, git commit, ...)
};

nlohmann::json skeleton_to_json(const Skeleton& skeleton);
Skeleton skeleton_from_json(const nlohmann::json& j);  // throws ParseError

// Builds the manifest for a model trained on `dataset` (metrics are added by the caller).
nlohmann::json make_manifest(const TrainConfig& config, const Dataset& dataset);

// Reads and validates dir/manifest.json. Throws NotFound (no directory or manifest) or ParseError
// naming the field that is missing or inconsistent.
ModelSpec read_model_spec(const std::string& dir);

// Writes `manifest` plus whatever `write_files(tmp_dir)` creates into `dir`, atomically.
void write_checkpoint(const std::string& dir, const nlohmann::json& manifest,
                      const std::function<void(const std::string& tmp_dir)>& write_files);

// Parameters and buffers of `module` under `prefix.` names.
void add_module(torch::serialize::OutputArchive& archive, const torch::nn::Module& module,
                const std::string& prefix);
// Copies every parameter and buffer of `module` from `path` (names `prefix.`...), checking
// presence and shape; a ParseError names the file and the first mismatch.
void load_module(const std::string& path, torch::nn::Module& module, const std::string& prefix);

}  // namespace motion
