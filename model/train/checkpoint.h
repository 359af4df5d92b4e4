#pragma once
// A checkpoint is one directory: manifest.json (everything needed to interpret the weights, read
// by model_spec.h), weights.pt (libtorch archive of the VAE and discriminator parameters),
// weights.native (the VAE for the torch-free engine, docs/NATIVE_WEIGHTS.md) and, for resuming,
// trainer.pt (optimiser and RNG state). Written to a temporary sibling and renamed into place.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "model/generate/model_spec.h"
#include "model/net/module_io.h"

namespace motion {

// Builds the manifest for a model trained on `dataset` (metrics are added by the caller).
nlohmann::json make_manifest(const TrainConfig& config, const Dataset& dataset);

// The manifest's "foot_ground" entry (foot_lock.h) from the train split's trials as captured;
// null for a skeleton without feet.
nlohmann::json foot_ground_entry(const Dataset& dataset);

// Writes `manifest` plus whatever `write_files(tmp_dir)` creates into `dir`, atomically.
void write_checkpoint(const std::string& dir, const nlohmann::json& manifest,
                      const std::function<void(const std::string& tmp_dir)>& write_files);

// The native engine's weights file (docs/NATIVE_WEIGHTS.md) of the VAE's parameters, named as
// torch names them (no prefix), and the manifest entry naming it with its CRC-32.
std::string native_weights_bytes(const torch::nn::Module& vae);
void record_native_weights(nlohmann::json& manifest, const std::string& bytes);

}  // namespace motion
