#pragma once
// The paper's evaluation protocol (docs/RESULTS.md, "The paper's protocol"; Action2Motion's): FID
// and diversity of feature-network features over fixed-length windows, replicated with fresh
// samples, plus the classifier-free checks, for a model and for the real floor (real vs real).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/dataset.h"
#include "model/eval/evaluator_training.h"
#include "model/eval/feature_network.h"
#include "model/eval/interval.h"
#include "model/eval/kinematic_checks.h"
#include "model/generate/generator.h"

namespace motion::eval {

struct ProtocolConfig {
  int replications = 20;
  int samples = 200;            // generated sequences (or real draws) per replication
  int diversity_pairs = 200;
  int stride = 4;               // frames between real test windows (the FID reference)
  uint64_t seed = 1;
  double contact_height = 0.05; // m above the real floor that counts as foot contact
  int rollouts = 8;             // long-horizon stability: sessions ...
  int rollout_frames = 10000;   // ... of this many frames each
  int batch = 256;              // sessions per batched generator step
};
nlohmann::json to_json(const ProtocolConfig& config);

// The real side of every comparison, built once from a model's data selection.
struct RealReference {
  FeatureNetworkConfig net;               // window length, joints and frame of the evaluator
  std::vector<PositionClip> test_clips, train_clips;  // world positions, metres
  std::vector<Motion> test_motions;       // BVH channel frames of test_clips (seed poses)
  WindowSet test_windows, train_windows;  // normalised, every `stride` frames
  std::vector<std::pair<int, int>> test_starts, train_starts;  // (clip, start) of each window
  FeatureSet test_features;
  MotionSamples test_samples;             // speed/acceleration/foot heights over test windows
  FootJoints feet;
  double floor = 0;                       // m, from real foot heights
  StabilityLimits limits;
  std::vector<std::string> test_trials;
};

// Loads `data` (mirroring off) and builds the reference with the evaluator `net`. Throws
// InvalidArgument when the evaluator's skeleton or fps differs from the data's.
RealReference build_reference(const FeatureNetwork& net, DatasetConfig data, const ProtocolConfig& config);

struct KinematicResult {
  Interval speed_w1, acceleration_w1, mean_speed, skating, contact_fraction;
};

struct StabilityResult {
  int rollouts = 0, frames = 0;
  int non_finite = 0, exploded = 0, frozen = 0;  // rollouts affected
  double tail_speed_ratio = 0;                   // mean over rollouts of tail speed / real mean speed
  double max_extent = 0;                         // m, largest over rollouts
  double seconds = 0;
};

struct EvaluationResult {
  std::string name;                  // row label: a model version or "real: ..."
  std::string kind;                  // model | real
  Interval fid, diversity;
  std::vector<double> fid_values, diversity_values;
  KinematicResult kinematics;
  bool has_stability = false;
  StabilityResult stability;
  nlohmann::json details;            // model manifest excerpts, style, timings
};
nlohmann::json to_json(const EvaluationResult& r);

// A model: each replication starts `samples` sessions from real test-split poses (uniform over
// the reference's test windows), generates the window length, and compares. `progress` gets
// {"event":"progress","step","steps"} per replication and rollout chunk.
EvaluationResult evaluate_generator(const Generator& generator, StyleMode style, float noise_scale,
                                    const FeatureNetwork& net, const RealReference& ref,
                                    const ProtocolConfig& config, const ProgressFn& progress);

// The real floor: "train vs test" (samples train windows against the test reference) and
// "test vs test" (the test windows split at random into two disjoint halves, by trial and start
// frame, each replication).
std::vector<EvaluationResult> real_floor(const FeatureNetwork& net, const RealReference& ref,
                                         const ProtocolConfig& config, const ProgressFn& progress);

// The data selection a model was trained on (its manifest's config.data), with the data root
// replaced when `data_root` is not empty; also the manifest's training record (steps, seconds)
// and config, for the report. Throws NotFound / ParseError naming the manifest.
struct ModelRecord {
  DatasetConfig data;
  nlohmann::json summary;
};
ModelRecord read_model_record(const std::string& model_dir, const std::string& data_root);

// One Markdown table, a row per result (FID, diversity and the classifier-free columns).
std::string markdown_table(const std::vector<EvaluationResult>& rows);

}  // namespace motion::eval
