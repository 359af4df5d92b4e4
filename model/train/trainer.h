#pragma once
// The training loop of paper section 3.5: pairs (x_t, x_t+1) (or short rollouts), eq. 8-13,
// separate Adam optimisers for the VAE and the discriminator, periodic test-split validation,
// checkpoints and exact resume. Torch stays behind the pimpl so the CLI compiles fast.
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "model/data/dataset.h"
#include "model/train/train_config.h"

namespace motion {

// Receives one JSON object per event: {"event": "progress" | "validation" | "checkpoint", ...}.
using ProgressFn = std::function<void(const nlohmann::json&)>;

class Trainer {
 public:
  Trainer(const TrainConfig& config, Dataset dataset);
  // Continues the run saved in `dir` (its manifest, weights and trainer state). `adjust` may
  // change [train] settings (a fine-tuning stage: rollout, loss weights, learning rates, steps);
  // InvalidArgument if it changes the data, the model or the seed.
  static std::unique_ptr<Trainer> resume(const std::string& dir,
                                         const std::function<void(TrainConfig&)>& adjust = {});
  // Starts a fine-tuning run from the weights in `dir`, which need no trainer state (a shipped
  // model has none): its data, model and seed as resume(), its step count and training time go
  // on; the optimisers and the recovery pool start new, the random
  // streams from seed + step.
  static std::unique_ptr<Trainer> fine_tune(const std::string& dir,
                                            const std::function<void(TrainConfig&)>& adjust = {});
  ~Trainer();

  const TrainConfig& config() const;
  int step() const;
  // Trains until `config().steps`, checkpointing into `out_dir` every checkpoint_every steps
  // and at the end. When `*stop` turns true (a signal handler may set it) the run ends after the
  // current step with a checkpoint, so a resume loses nothing; returns false then.
  bool run(const std::string& out_dir, const ProgressFn& progress,
           const std::atomic<bool>* stop = nullptr);
  // One optimisation step of both networks (no validation, no checkpoint); returns its losses.
  nlohmann::json train_step();
  // Temporal loss on a held-out split with the inference style input: sampled z ("val_t"),
  // z = mu ("val_t_mean"), the copy-the-current-pose baseline ("copy_t") and the
  // constant-velocity baseline 2 x_t - x_t-1 ("velocity_t"). `split`: validation | test; empty:
  // validation when the run has one, else test. InvalidArgument for a split the run lacks.
  nlohmann::json validate(const std::string& split = "");
  void save(const std::string& dir);

 private:
  struct Impl;
  explicit Trainer(std::unique_ptr<Impl> impl);
  // The run saved in `dir` with `adjust` applied to its [train] settings, its weights loaded.
  static std::unique_ptr<Impl> load_run(const std::string& dir,
                                        const std::function<void(TrainConfig&)>& adjust);
  std::unique_ptr<Impl> impl_;
};

// `motion-train export DIR`: writes the native weights file of an existing checkpoint from its
// weights.pt and records it in its manifest (each file replaced atomically). With `filters`, the
// manifest's filters are replaced and what the manifest derives from the model's training split
// (read from `data_root`, or the manifest's when empty) is rebuilt: the projector's pose database,
// the foot ground, the control's statistics.
void export_model(const std::string& dir, const std::optional<FilterConfig>& filters = std::nullopt,
                  const std::string& data_root = "");

}  // namespace motion
