#pragma once
// Everything a training run depends on: data selection, network sizes and the optimisation
// settings. Read from a TOML file ([data], [model], [train] tables), overridden by CLI flags, and
// stored in manifest.json so a run can be resumed or repeated exactly.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/dataset.h"
#include "model/generate/motion_filters.h"
#include "model/net/model_config.h"

namespace motion {

struct TrainConfig {
  DatasetConfig data;
  ModelConfig model;
  FilterConfig filters;            // what the generator does after the network ([filters])
  int batch = 64;
  int steps = 6000;
  double lr_vae = 1e-3;
  // > 0: the VAE's learning rate falls from lr_vae at step 0 to this at `steps` along a cosine
  // (the schedule lives in the config, not in a chain of stages; docs/MODEL.md, session 10).
  double lr_vae_final = 0;
  double lr_disc = 1e-4;
  double weight_decay = 0;        // Adam L2 on the VAE
  double w_t = 1, w_kl = 1e-3, w_d = 0.01;  // eq. 8 weights
  // Joint-speed matching (not in the paper): per joint, the squared difference between the speed
  // of a rollout step and of the real step (normalised units); counters the damping an MSE
  // rollout loss rewards once the future is uncertain (docs/MODEL.md, session 3).
  double w_speed = 0;
  double w_accel = 0;             // the same for the change of the step (acceleration)
  // Least-squares adversarial weight of a discriminator on the rollout's whole window of
  // generated poses against the real clip's (not in the paper; 0: off; docs/MODEL.md, session 5).
  double w_window = 0;
  // "probability": the discriminator ends in a sigmoid (the paper: d is a probability);
  // "least_squares": its raw score meets the same MSEs (Mao et al. 2017), which do not saturate.
  std::string gan = "probability";
  int kl_warmup = 0;              // steps over which w_kl ramps linearly from 0
  double free_bits = 0;           // nats per latent dimension (0: plain eq. 13)
  double clip_grad = 1.0;         // gradient-norm clipping of both optimisers (0: off)
  double style_dropout = 0;       // probability of replacing x_t+1 by the inference style input
  std::string style_mode = "current";  // inference style input: ones | current
  int rollout = 1;                // steps per sample; > 1 feeds predictions back (1: pairs)
  // "frames": training windows uniformly (labels as often as they have frames); "labels": each
  // label equally often, then uniformly within it (not in the paper; docs/MODEL.md, session 5);
  // "trials": each label equally often, then each of its source trials (with its mirrored copy
  // and resampling phases), then uniformly within it (docs/MODEL.md, session 6).
  std::string sampling = "frames";
  // Recovery training (not in the paper): this fraction of each batch starts from states the
  // model itself reached at the end of earlier rollouts (a pool of recovery_pool states), and is
  // taught the real clip nearest to that state (docs/MODEL.md, session 4): the model sees, and
  // learns to leave, the poses it drifts into.
  double recovery = 0;
  int recovery_pool = 4096;
  // true: once the pool is full only the pooled rows' ends go back into it, so its rollouts chain
  // to any length; false: every row's end does (mean depth rollout / (1 - recovery)).
  bool recovery_chain = true;
  // Which features find the nearest real clip: "all" (x_t and x_t-1 whole) or "body" (without the
  // root's heading change and planar displacement, so the path the clip teaches follows from the
  // body's pose, not from the path the model drifted into; docs/MODEL.md, session 6).
  std::string recovery_match = "all";
  // Joints left out of that match, with everything below them (names of the data's skeleton):
  // a clip is then found by the rest of the body, and its own values of these joints are taught
  // (a rollout with raised arms meets a clip found by its legs and trunk, with that clip's arms).
  // Measured worse for the arms than the whole match (docs/MODEL.md, session 8); empty by default.
  std::vector<std::string> recovery_ignore;
  double input_noise = 0;         // std of noise added to the starting pose (normalised units)
  // "independent": x_t and x_t-1 get their own noise (the velocity x_t - x_t-1 gets sqrt(2) x
  // input_noise); "shared": both get the same draw, so the velocity the model reads stays real.
  std::string input_noise_mode = "independent";
  uint64_t seed = 1;
  int threads = 1;                // intra-op threads
  int val_every = 500;            // steps between test-split validations (0: only at the end)
  int checkpoint_every = 0;       // steps between checkpoints (0: only at the end)
  int log_every = 50;             // steps between progress reports

  void validate() const;          // throws InvalidArgument naming the bad field
};

void to_json(nlohmann::json& j, const TrainConfig& c);
void from_json(const nlohmann::json& j, TrainConfig& c);  // missing keys keep their defaults
void to_json(nlohmann::json& j, const DatasetConfig& c);
void from_json(const nlohmann::json& j, DatasetConfig& c);

// Reads a TOML config file; unknown keys are an error (typos must not pass silently).
TrainConfig read_train_config(const std::string& path);

}  // namespace motion
