#pragma once
// Everything a training run depends on: data selection, network sizes and the optimisation
// settings. Read from a TOML file ([data], [model], [train] and [filters] tables), overridden by
// CLI flags, and stored in manifest.json so a run can be resumed or repeated exactly. Each knob
// is declared once, in its table (train_knobs(), model_knobs(), dataset_knobs()), which gives its
// name, help, allowed values and flag; docs/MODEL.md says what each measured.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/config_knobs.h"
#include "model/data/dataset.h"
#include "model/generate/motion_filters.h"
#include "model/net/model_config.h"

namespace motion {

// How training windows are drawn: uniformly; each label equally often; each label, then each of
// its source trials (with its mirrored copy and resampling phases) equally often.
enum class Sampling { kFrames, kLabels, kTrials };
// The style input at inference, which style_dropout trains with: ones, or the current pose.
enum class InferenceStyle { kOnes, kCurrent };
// Input noise on x_t and x_t-1: independent draws, or one shared draw (the velocity stays real).
enum class NoiseMode { kIndependent, kShared };
// Features that find the real clip nearest to a pooled state: all, or without the root's path.
enum class RecoveryMatch { kAll, kBody };

template <>
struct Choices<Sampling> {
  static constexpr std::array<const char*, 3> names{"frames", "labels", "trials"};
};
template <>
struct Choices<InferenceStyle> {
  static constexpr std::array<const char*, 2> names{"ones", "current"};
};
template <>
struct Choices<NoiseMode> {
  static constexpr std::array<const char*, 2> names{"independent", "shared"};
};
template <>
struct Choices<RecoveryMatch> {
  static constexpr std::array<const char*, 2> names{"all", "body"};
};

struct TrainConfig {
  DatasetConfig data;
  ModelConfig model;
  FilterConfig filters;            // what the generator does after the network ([filters])
  int batch = 64;
  int steps = 6000;
  double lr_vae = 1e-3;
  // > 0: the VAE's learning rate falls from lr_vae at step 0 to this at `steps` along a cosine
  // (the schedule lives in the config, not in a chain of stages; docs/MODEL.md, "Training").
  double lr_vae_final = 0;
  double lr_disc = 1e-4;
  double weight_decay = 0;        // Adam L2 on the VAE
  double w_t = 1, w_kl = 1e-3, w_d = 0.01;  // eq. 8 weights
  // Joint-speed matching (not in the paper): per joint, the squared difference between the speed
  // of a rollout step and of the real step (normalised units); counters the damping an MSE
  // rollout loss rewards once the future is uncertain (docs/MODEL.md, "Losses").
  double w_speed = 0;
  // Second-difference matching (not in the paper): MSE between the rollout's per-feature second
  // differences and the real clip's; a frame-to-frame jitter the pose MSE barely sees is 4x larger
  // in them (docs/MODEL.md "Lever 9").
  double w_second_diff = 0;
  // Inference only (training draws white noise; drawing this way there measured no better): > 0,
  // the latent noise is an AR(1) process whose correlation halves over this many seconds, each
  // frame's draw still N(0, 1), so a deviation lasts for a step instead of flickering frame to
  // frame (docs/MODEL.md "Lever 10"); 0: a fresh draw each frame (the paper's).
  double noise_halflife = 0;
  int kl_warmup = 0;              // steps over which w_kl ramps linearly from 0
  double free_bits = 0;           // nats per latent dimension (0: plain eq. 13)
  double clip_grad = 1.0;         // gradient-norm clipping of every optimiser (0: off)
  double style_dropout = 0;       // probability of replacing x_t+1 by the inference style input
  InferenceStyle style_mode = InferenceStyle::kCurrent;
  int rollout = 1;                // steps per sample; > 1 feeds predictions back (1: pairs)
  Sampling sampling = Sampling::kFrames;  // docs/MODEL.md, "Training"; docs/HISTORY.md
  // Recovery training (not in the paper): this fraction of each batch starts from states the
  // model itself reached at the end of earlier rollouts (a pool of recovery_pool states), and is
  // taught the real clip nearest to that state (docs/MODEL.md, "Training"): the model sees, and
  // learns to leave, the poses it drifts into.
  double recovery = 0;
  int recovery_pool = 4096;
  // true: once the pool is full only the pooled rows' ends go back into it, so its rollouts chain
  // to any length; false: every row's end does (mean depth rollout / (1 - recovery)).
  bool recovery_chain = true;
  // "body" leaves the root's heading change and planar displacement out of the match, so the
  // path the clip teaches follows from the body's pose, not from the path the model drifted into
  // (docs/HISTORY.md, the mb stages).
  RecoveryMatch recovery_match = RecoveryMatch::kAll;
  double input_noise = 0;         // std of noise added to the starting pose (normalised units)
  NoiseMode input_noise_mode = NoiseMode::kIndependent;
  uint64_t seed = 1;
  int threads = 1;                // intra-op threads
  int val_every = 500;            // steps between validations (0: only at the end)
  int checkpoint_every = 0;       // steps between checkpoints (0: only at the end)
  int log_every = 50;             // steps between progress reports
  // Test trials the manifest keeps as seed clips, per label, spread over them (0: every one). A
  // large data set's test split (Bandai-Namco: ~200 takes, ~30 MB of features) would not ship.
  int seed_clips = 0;

  void validate() const;          // throws InvalidArgument naming the bad field
};

// The [train] table's knobs; seed may not change on --resume, the rest may.
const std::vector<Knob<TrainConfig>>& train_knobs();
// Every knob of a training config, [data], [model] and [train] (not [filters], which
// FilterConfig reads itself), in the order of the command line's help.
const std::vector<Knob<TrainConfig>>& all_train_config_knobs();

void to_json(nlohmann::json& j, const TrainConfig& c);
// Missing keys keep their defaults; unknown keys, and removed knobs set to anything but their
// old default, are InvalidArgument naming the key.
void from_json(const nlohmann::json& j, TrainConfig& c);

// Reads a TOML config file; unknown keys are an error (typos must not pass silently).
TrainConfig read_train_config(const std::string& path);

}  // namespace motion
