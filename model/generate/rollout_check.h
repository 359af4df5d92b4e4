#pragma once
// Long rollouts from every test seed, judged against the real test motion (the shipped model's
// bar, models/README.md): no freezing (mean joint speed over the last frames at least half the
// real mean) and no explosion (every feature channel inside the real range, train and test,
// widened by 50%).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "model/generate/engine.h"
#include "model/generate/generator.h"

namespace motion {

struct RolloutOptions {
  int frames = 10000;
  int tail = 1000;               // frames at the end whose speed is compared with real
  float noise_scale = 1;
  std::optional<StyleMode> style;  // unset: the model's default style
  uint64_t rng_seed = 1;
  int max_seeds = 0;             // 0: every seed trial of the model
  int seed_frame = 1;            // frame of each seed trial to start at
  bool joint_limits = true;      // the generator's clamp to the training range (off: raw model)
  bool filters = true;           // the model's filters (off: the network alone)
  Engine engine = Engine::kNative;
};

struct RolloutResult {
  std::string trial, label;
  double tail_speed = 0;         // m/s, mean over joints (root-relative) and the tail frames
  // Mean |normalised feature| over the tail (non-constant channels): how far from the data the
  // pose has drifted; compare with the real clips' value (the 'drift' of a plausible pose).
  double tail_drift = 0;
  // The root's path over the tail: planar speed (m/s) and net turn rate (|sum of heading
  // changes| / duration, deg/s). A character that circles on the spot turns fast and goes nowhere.
  double tail_root_speed = 0, tail_turn_rate = 0;
  double tail_root_height = 0;   // m, mean over the tail: a body floating above its legs' reach
  double tail_foot_height = 0;   // m, mean over the tail of the lowest joint's height above y = 0
  bool finite = true;
  bool frozen = false, exploded = false;
  std::string worst_channel;     // the channel furthest outside (or nearest to) the widened range
  double worst_excess = 0;       // how far outside, in units of that channel's real range (<= 0: inside)
};

struct RolloutReport {
  double real_speed = 0;         // m/s over the seed (test) clips
  // m/s over the seed clips of each label: a rollout is frozen under half its seed label's (a
  // walk is not held to the pooled speed of walks and runs)
  std::map<std::string, double> real_label_speed;
  double real_drift = 0;         // mean |normalised feature| over the seed clips
  double real_root_speed = 0;    // m/s, mean over the seed clips
  double real_turn_rate = 0;     // deg/s, mean over the seed clips of their net turn rate
  double real_root_height_min = 0, real_root_height_max = 0;  // m, over the seed clips' frames
  double real_foot_height = 0;   // m, mean over the seed clips' frames of the lowest joint's height
  StyleMode style = StyleMode::kCurrent;  // the style mode the rollouts used
  std::vector<RolloutResult> results;
  bool pass() const;
};

// Joint speed of a feature sequence (raw features, frames x dim): mean over frames and non-root
// joints of |d(p_j - p_root)/dt| in m/s, heading removed.
double mean_joint_speed(const std::string& model_dir, const std::vector<float>& raw_features,
                        int frames);

RolloutReport check_rollouts(const std::string& model_dir, const RolloutOptions& options,
                             int threads = 1);

}  // namespace motion
