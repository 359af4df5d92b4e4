// motion-train: trains the AdaIN VAE-GAN and writes a checkpoint directory (models/README.md).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "model/data/error.h"
#include "model/runtime/native_weights.h"
#include "model/train/trainer.h"

namespace {

// SIGTERM (motion-server's Cancel, a shutdown) ends the run after the current step with a
// checkpoint, so `--resume` continues it.
std::atomic<bool> stop_requested{false};
extern "C" void on_sigterm(int) { stop_requested = true; }

// A one-line bar with ETA and the current losses (TTY), or the events as JSON lines.
struct Progress {
  bool json = false;
  void operator()(const nlohmann::json& e) const {
    if (json) {
      std::cout << e.dump() << std::endl;
      return;
    }
    const std::string kind = e.at("event");
    if (kind == "progress") {
      const int step = e.at("step"), steps = e.at("steps");
      const int width = 30, filled = steps > 0 ? width * step / steps : width;
      const double eta = e.at("eta_s");
      fmt::print("\r[{}{}] {}/{} L_t {:.4f} KL {:.2f} adv {:.3f} L_d {:.3f} {:.0f} pairs/s ETA {:02d}:{:02d}  ",
                 std::string(filled, '#'), std::string(width - filled, '.'), step, steps,
                 e.value("loss_t", 0.0), e.value("loss_kl", 0.0), e.value("loss_adv", 0.0),
                 e.value("loss_d", 0.0), e.value("pairs_per_s", 0.0), int(eta) / 60, int(eta) % 60);
      std::fflush(stdout);
    } else if (kind == "validation") {
      fmt::print("\nstep {}: test L_t {:.4f} (z = mu: {:.4f}), copy-current-pose baseline {:.4f}\n",
                 e.at("step").get<int>(), e.value("val_t", 0.0), e.value("val_t_mean", 0.0),
                 e.value("copy_t", 0.0));
    }
  }
};

}  // namespace

// `motion-train export DIR`: the native engine's weights file for a checkpoint written before the
// trainer wrote one (docs/NATIVE_WEIGHTS.md).
int export_main(int argc, char** argv) {
  CLI::App app{"Write the native weights file of an existing checkpoint and record it in its manifest"};
  std::string dir, filters_config, data;
  app.add_option("DIR", dir, "checkpoint directory (manifest.json + weights.pt)")->required();
  app.add_option("--filters", filters_config,
                 "TOML config whose [filters] replace the model's (the projector's database is rebuilt)");
  app.add_option("--data", data, "folder holding index.tsv (default: the manifest's data root)");
  CLI11_PARSE(app, argc, argv);
  try {
    std::optional<motion::FilterConfig> filters;
    if (!filters_config.empty()) filters = motion::read_train_config(filters_config).filters;
    motion::export_model(dir, filters, data);
    fmt::print("wrote {}/{}\n", dir, motion::kNativeWeightsFile);
  } catch (const motion::NotFound& e) {
    std::cerr << "motion-train export: not found: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "motion-train export: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "export") return export_main(argc - 1, argv + 1);
  std::signal(SIGTERM, on_sigterm);
  CLI::App app{"Train the AdaIN VAE-GAN of PAPER.md on CMU motion capture"};
  std::string config_path, out_dir, resume_dir, from_dir, progress_mode = "auto";
  motion::TrainConfig c;
  const char* env_data = std::getenv("MOTION_DATA_DIR");
  c.data.data_root = env_data ? std::string(env_data) + "/cmu" : "../shared/data/cmu";
  // Flags override the config file; remember which were given.
  std::optional<std::string> data_root, variant, style_mode, release;
  std::optional<int> steps, threads, batch, rollout, recovery_pool, kl_warmup, val_every, checkpoint_every, log_every;
  std::optional<uint64_t> seed;
  std::optional<double> style_dropout, lr_vae, lr_vae_final, lr_disc, w_kl, w_d, w_t, w_speed, w_accel, free_bits,
      weight_decay, input_noise, recovery, w_window, clip_grad, fps, style_bound;
  std::optional<std::vector<std::string>> recovery_ignore;
  std::optional<bool> recovery_chain, mirror, residual, previous_pose, conditional;
  std::optional<std::string> style_stats, discriminator_input, input_noise_mode, rotation, gan, sampling,
      recovery_match, root_path, root_height;
  std::optional<int> latent, condition_size;
  // The data, the model and the seed belong to a run's weights and normaliser: --resume and --from refuse them.
  CLI::Option_group* fixed = app.add_option_group("Data and model", "fixed for a run (refused with --resume and --from)");
  fixed->add_option("--config", config_path, "TOML config file ([data], [model], [train] tables)");
  app.add_option("--out", out_dir, "checkpoint directory to write")->required();
  auto* resume_option = app.add_option("--resume", resume_dir, "continue the run saved in this checkpoint directory ([train] flags may change)");
  app.add_option("--from", from_dir,
                 "fine-tune the weights in this checkpoint directory, which needs no trainer state (a shipped model): "
                 "as --resume, but with new optimisers and recovery pool")
      ->excludes(resume_option);
  app.add_option("--data", data_root,
                 "folder holding index.tsv (default $MOTION_DATA_DIR/cmu or ../shared/data/cmu); with --resume or --from: "
                 "where the run's data are now (they must be the same data)");
  fixed->add_option("--release", release, "data release (mb, daz, ...)");
  fixed->add_option("--fps", fps, "model frame rate");
  app.add_option("--steps", steps, "total optimisation steps");
  app.add_option("--threads", threads, "intra-op threads");
  fixed->add_option("--seed", seed, "seed of initialisation, sampling and noise");
  fixed->add_option("--variant", variant, "adain | none | gru | lstm");
  app.add_option("--style-dropout", style_dropout, "probability of replacing the style input by the inference input");
  app.add_option("--style-mode", style_mode, "inference style input: ones | current");
  app.add_option("--batch", batch, "batch size");
  app.add_option("--rollout", rollout, "steps per sample fed back (1 = the paper's pairs)");
  app.add_option("--sampling", sampling, "frames (training windows uniformly) | labels (each label equally often) | trials (each label, then each of its trials, equally often)");
  app.add_option("--lr-vae", lr_vae, "VAE Adam learning rate");
  app.add_option("--lr-vae-final", lr_vae_final, "> 0: the VAE learning rate follows a cosine from --lr-vae to this at --steps");
  app.add_option("--lr-disc", lr_disc, "discriminator Adam learning rate");
  app.add_option("--w-t", w_t, "temporal loss weight");
  app.add_option("--w-kl", w_kl, "KL weight");
  app.add_option("--w-d", w_d, "adversarial weight");
  app.add_option("--w-speed", w_speed, "joint-speed matching weight (not in the paper)");
  app.add_option("--w-accel", w_accel, "joint-acceleration matching weight (not in the paper)");
  app.add_option("--w-window", w_window, "weight of the discriminator on rollout windows (not in the paper)");
  app.add_option("--gan", gan, "probability (sigmoid discriminator) | least_squares (raw score)");
  app.add_option("--kl-warmup", kl_warmup, "steps of linear KL warm-up");
  app.add_option("--free-bits", free_bits, "KL floor per latent dimension (nats)");
  app.add_option("--weight-decay", weight_decay, "VAE weight decay");
  app.add_option("--recovery", recovery,
                 "fraction of each batch started from the model's own rollout ends (not in the paper)");
  app.add_option("--recovery-pool", recovery_pool, "rollout end states kept for --recovery");
  app.add_option("--recovery-chain", recovery_chain,
                 "true: only recovery rows' ends refill the full pool (chained rollouts); false: every row's");
  app.add_option("--root-path", root_path,
                 "state (the root's heading change and displacement are read and added to, like every feature) | output (only predicted); may change on --resume");
  app.add_option("--root-height", root_height,
                 "state (the root's height is read and added to) | output (only predicted, from the body); may change on --resume");
  app.add_option("--recovery-match", recovery_match,
                 "features that find the nearest real clip: all | body (without the root's heading change and displacement)");
  app.add_option("--recovery-ignore", recovery_ignore,
                 "joints (skeleton names, comma-separated) left out of that match with everything below them")
      ->delimiter(',');
  app.add_option("--input-noise", input_noise, "std of noise on the input poses");
  app.add_option("--input-noise-mode", input_noise_mode,
                 "independent | shared (x_t and x_t-1 get the same noise: the velocity stays real)");
  app.add_option("--clip-grad", clip_grad, "gradient-norm clip (0: off)");
  fixed->add_option("--mirror", mirror, "add mirrored training clips (true/false)");
  fixed->add_option("--rotation", rotation, "joint rotation features: euler | 6d");
  fixed->add_option("--residual", residual, "x_hat = x_t + decoder output (true/false)");
  fixed->add_option("--previous-pose", previous_pose, "encoder also reads x_t - x_t-1 (true/false)");
  fixed->add_option("--style-stats", style_stats, "style statistics: joint | pose");
  fixed->add_option("--latent", latent, "latent size");
  fixed->add_option("--conditional", conditional,
                 "encoder reads x_t+1, decoder reads a condition of x_t, z ~ N(0, I) at inference (true/false)");
  fixed->add_option("--condition-size", condition_size, "size of the conditional model's condition");
  fixed->add_option("--style-bound", style_bound, "squash the style input to b * tanh(s / b) (0: off)");
  fixed->add_option("--discriminator-input", discriminator_input,
                 "pose (x_t+1) | motion (x_t+1 and x_t+1 - x_t)");
  app.add_option("--val-every", val_every, "steps between test-split validations");
  app.add_option("--checkpoint-every", checkpoint_every, "steps between checkpoints");
  app.add_option("--log-every", log_every, "steps between progress reports");
  app.add_option("--progress", progress_mode, "auto | bar | json")
      ->check(CLI::IsMember({"auto", "bar", "json"}));
  CLI11_PARSE(app, argc, argv);

  // [train] settings may also change when a run is resumed (a fine-tuning stage), and the data's
  // place; the data and the model may not, since the weights and the normaliser belong to them.
  auto apply_train_flags = [&](motion::TrainConfig& t) {
    if (data_root) t.data.data_root = *data_root;
    if (steps) t.steps = *steps;
    if (threads) t.threads = *threads;
    if (style_dropout) t.style_dropout = *style_dropout;
    if (style_mode) t.style_mode = *style_mode;
    if (batch) t.batch = *batch;
    if (rollout) t.rollout = *rollout;
    if (sampling) t.sampling = *sampling;
    if (lr_vae) t.lr_vae = *lr_vae;
    if (lr_vae_final) t.lr_vae_final = *lr_vae_final;
    if (lr_disc) t.lr_disc = *lr_disc;
    if (w_t) t.w_t = *w_t;
    if (w_kl) t.w_kl = *w_kl;
    if (w_d) t.w_d = *w_d;
    if (w_speed) t.w_speed = *w_speed;
    if (w_accel) t.w_accel = *w_accel;
    if (w_window) t.w_window = *w_window;
    if (gan) t.gan = *gan;
    if (kl_warmup) t.kl_warmup = *kl_warmup;
    if (free_bits) t.free_bits = *free_bits;
    if (weight_decay) t.weight_decay = *weight_decay;
    if (input_noise) t.input_noise = *input_noise;
    if (recovery) t.recovery = *recovery;
    if (recovery_pool) t.recovery_pool = *recovery_pool;
    if (recovery_chain) t.recovery_chain = *recovery_chain;
    if (recovery_match) t.recovery_match = *recovery_match;
    if (recovery_ignore) t.recovery_ignore = *recovery_ignore;
    if (root_path) t.model.root_path = *root_path;
    if (root_height) t.model.root_height = *root_height;
    if (input_noise_mode) t.input_noise_mode = *input_noise_mode;
    if (clip_grad) t.clip_grad = *clip_grad;
    if (val_every) t.val_every = *val_every;
    if (checkpoint_every) t.checkpoint_every = *checkpoint_every;
    if (log_every) t.log_every = *log_every;
  };
  std::vector<std::string> fixed_flags;
  for (const CLI::Option* o : fixed->get_options())
    if (o->count() > 0) fixed_flags.push_back(o->get_name());

  try {
    std::unique_ptr<motion::Trainer> trainer;
    if (!resume_dir.empty() || !from_dir.empty()) {
      const char* flag = resume_dir.empty() ? "--from" : "--resume";
      if (!fixed_flags.empty())
        throw motion::InvalidArgument(fmt::format(
            "{} continues a run with its own data, model and seed, so {} may not be given: "
            "only [train] flags (steps, batch, rollout, learning rates, loss weights, noise, ...) may change",
            flag, fmt::join(fixed_flags, ", ")));
      trainer = resume_dir.empty() ? motion::Trainer::fine_tune(from_dir, apply_train_flags)
                                   : motion::Trainer::resume(resume_dir, apply_train_flags);
    } else {
      if (!config_path.empty()) {
        const std::string root = c.data.data_root;
        c = motion::read_train_config(config_path);
        if (c.data.data_root.empty()) c.data.data_root = root;
      }
      if (release) c.data.release = *release;
      if (fps) c.data.fps = *fps;
      if (mirror) c.data.mirror = *mirror;
      if (rotation) c.data.rotation = *rotation;
      if (variant) c.model.variant = *variant;
      if (residual) c.model.residual = *residual;
      if (previous_pose) c.model.previous_pose = *previous_pose;
      if (style_stats) c.model.style_stats = *style_stats;
      if (latent) c.model.latent = *latent;
      if (conditional) c.model.conditional = *conditional;
      if (condition_size) c.model.condition_size = *condition_size;
      if (discriminator_input) c.model.discriminator_input = *discriminator_input;
      if (style_bound) c.model.style_bound = *style_bound;
      if (seed) c.seed = *seed;
      apply_train_flags(c);
      c.validate();
      trainer = std::make_unique<motion::Trainer>(c, motion::Dataset::load(c.data));
    }
    Progress progress;
    progress.json = progress_mode == "json" || (progress_mode == "auto" && !isatty(STDOUT_FILENO));
    if (!trainer->run(out_dir, progress, &stop_requested)) {
      if (progress.json)
        std::cout << nlohmann::json{{"event", "stopped"}, {"dir", out_dir}, {"step", trainer->step()}}.dump()
                  << std::endl;
      else
        fmt::print("\nSIGTERM: wrote checkpoint {} at step {}\n", out_dir, trainer->step());
      return 128 + SIGTERM;
    }
    if (progress.json)
      std::cout << nlohmann::json{{"event", "done"}, {"dir", out_dir}, {"step", trainer->step()}}.dump()
                << std::endl;
    else
      fmt::print("\nwrote checkpoint {}\n", out_dir);
  } catch (const motion::InvalidArgument& e) {
    std::cerr << "motion-train: invalid argument: " << e.what() << "\n";
    return 2;
  } catch (const motion::NotFound& e) {
    std::cerr << "motion-train: not found: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "motion-train: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
