#pragma once
// What manifest.json holds, parsed and validated (torch-free: the native engine reads it too).
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/control.h"
#include "model/data/data_licence.h"
#include "model/data/dataset.h"
#include "model/generate/foot_lock.h"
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
  PoseDatabase pose_database;    // the projector's poses (empty unless train.filters.projection > 0)
  std::optional<FootGround> foot_ground;  // where the toes are planted (manifest "foot_ground")
  std::optional<ControlStats> control;    // model.control: its training data's (manifest "control")
  std::vector<DataSource> data_sources;   // what it was trained on (manifest_data_sources)
  nlohmann::json manifest;       // the whole file (metrics, split, git commit, ...)
};

nlohmann::json skeleton_to_json(const Skeleton& skeleton);
Skeleton skeleton_from_json(const nlohmann::json& j);  // throws ParseError

// The manifest's "data_sources" (one entry per release trained on, data_licence.h) and
// "commercial_use" (whether every source allows it).
void record_data_sources(nlohmann::json& manifest, const std::vector<DataSource>& sources);
// What the model of `manifest` (read from `path`) was trained on: its "data_sources", or, in a
// manifest written before it recorded them, the source of its config's [data] release. Throws
// ParseError naming `path` and the release when a release is unknown, an entry's licence or
// commercial_use is not the table's, the list lacks the [data] release or "commercial_use"
// disagrees with it.
std::vector<DataSource> manifest_data_sources(const nlohmann::json& manifest, const std::string& path);

// Reads and validates dir/manifest.json. Throws NotFound (no directory or manifest) or ParseError
// naming the field that is missing or inconsistent.
ModelSpec read_model_spec(const std::string& dir);

}  // namespace motion
