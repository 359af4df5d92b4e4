#include "model/train/train_config.h"

#include <fmt/format.h>

#include "model/data/data_licence.h"
#include "model/data/error.h"
#include "model/data/toml_file.h"

namespace motion {

const std::vector<Knob<TrainConfig>>& train_knobs() {
  using C = TrainConfig;
  static const std::vector<Knob<C>> table = [] {
    std::vector<Knob<C>> t = {
        knob("batch", &C::batch, "batch size").range(1, 65536),
        knob("steps", &C::steps, "total optimisation steps").at_least(0),
        knob("lr_vae", &C::lr_vae, "VAE Adam learning rate").range(0, 1, "()"),
        knob("lr_vae_final", &C::lr_vae_final,
             "> 0: the VAE learning rate follows a cosine from lr_vae to this at `steps`"),
        knob("lr_disc", &C::lr_disc, "discriminators' Adam learning rate").range(0, 1, "()"),
        knob("weight_decay", &C::weight_decay, "VAE weight decay").at_least(0),
        knob("w_t", &C::w_t, "temporal loss weight").at_least(0),
        knob("w_kl", &C::w_kl, "KL weight").at_least(0),
        knob("w_d", &C::w_d, "adversarial weight").at_least(0),
        knob("w_speed", &C::w_speed, "joint-speed matching weight (not in the paper)").at_least(0),
        knob("w_second_diff", &C::w_second_diff,
             "weight of matching the rollout's second differences to the real clip's (not in the paper)")
            .at_least(0),
        knob("noise_halflife", &C::noise_halflife,
             "inference: seconds over which the latent noise's correlation halves (0: a fresh draw each frame)")
            .at_least(0),
        knob("kl_warmup", &C::kl_warmup, "steps of linear KL warm-up").at_least(0),
        knob("free_bits", &C::free_bits, "KL floor per latent dimension (nats)").at_least(0),
        knob("clip_grad", &C::clip_grad, "gradient-norm clip (0: off)").at_least(0),
        knob("style_dropout", &C::style_dropout,
             "probability of replacing the style input by the inference input")
            .range(0, 1),
        knob("style_mode", &C::style_mode, "inference style input: ones | current"),
        knob("rollout", &C::rollout, "steps per sample fed back (1 = the paper's pairs)").range(1, 64),
        knob("sampling", &C::sampling,
             "frames (training windows uniformly) | labels (each label equally often) | trials "
             "(each label, then each of its trials, equally often)"),
        knob("recovery", &C::recovery,
             "fraction of each batch started from the model's own rollout ends (not in the paper)")
            .range(0, 1, "[)"),
        knob("recovery_pool", &C::recovery_pool, "rollout end states kept for recovery").range(1, 1 << 20),
        knob("recovery_chain", &C::recovery_chain,
             "true: only recovery rows' ends refill the full pool (chained rollouts); false: every row's"),
        knob("recovery_match", &C::recovery_match,
             "features that find the nearest real clip: all | body (without the root's heading "
             "change and displacement)"),
        knob("input_noise", &C::input_noise, "std of noise on the input poses").at_least(0),
        knob("input_noise_mode", &C::input_noise_mode,
             "independent | shared (x_t and x_t-1 get the same noise: the velocity stays real)"),
        knob("seed", &C::seed, "seed of initialisation, sampling and noise").run_scope(),
        knob("threads", &C::threads, "intra-op threads").range(1, 256),
        knob("val_every", &C::val_every, "steps between validations (0: only at the end)").at_least(0),
        knob("checkpoint_every", &C::checkpoint_every, "steps between checkpoints (0: only at the end)")
            .at_least(0),
        knob("log_every", &C::log_every, "steps between progress reports").range(1, 1e9),
        knob("seed_clips", &C::seed_clips,
             "test trials per label the manifest keeps as session seeds, spread over them (0: every one)")
            .range(0, 1e6),
    };
    for (auto& k : t) k.section = "train";
    return t;
  }();
  return table;
}

const std::vector<Knob<TrainConfig>>& all_train_config_knobs() {
  static const std::vector<Knob<TrainConfig>> table = [] {
    std::vector<Knob<TrainConfig>> t;
    for (const auto& k : dataset_knobs()) t.push_back(nested("data", &TrainConfig::data, k));
    for (const auto& k : model_knobs()) t.push_back(nested("model", &TrainConfig::model, k));
    t.insert(t.end(), train_knobs().begin(), train_knobs().end());
    return t;
  }();
  return table;
}

// Deleted after they measured worse (docs/MODEL.md, "Removed knobs"); old manifests carry them.
static const std::vector<RemovedKnob>& removed_train_knobs() {
  static const std::vector<RemovedKnob> removed = {
      {"w_accel", 0.0}, {"gan", "probability"}, {"recovery_ignore", nlohmann::json::array()}, {"w_window", 0.0},
      {"w_kl_session", 2e-4}, {"session_window", 48}};
  return removed;
}

void TrainConfig::validate() const {
  auto fail = [](const std::string& m) { throw InvalidArgument("train config: " + m); };
  model.validate();
  filters.validate();
  if (const std::string why = check_knobs(all_train_config_knobs(), *this); !why.empty()) fail(why);
  if (!(lr_vae_final >= 0 && lr_vae_final <= lr_vae))
    fail(fmt::format("lr_vae_final {} out of range [0, lr_vae {}]", lr_vae_final, lr_vae));
  // Refused before training, not at the first checkpoint: every manifest names its data's licence.
  data_source(data.release);
}

void to_json(nlohmann::json& j, const TrainConfig& c) {
  j = {{"data", c.data}, {"model", c.model}, {"filters", c.filters},
       {"train", knobs_to_json(train_knobs(), c)}};
}

void from_json(const nlohmann::json& j, TrainConfig& c) {
  if (!j.is_object()) throw InvalidArgument("train config: not a table");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "data") {
      it->get_to(c.data);
    } else if (it.key() == "model") {
      it->get_to(c.model);
    } else if (it.key() == "filters") {
      // FilterConfig reads its own table; its keys are those of a default one.
      if (!it->is_object()) throw InvalidArgument("filters: not a table");
      const nlohmann::json known = FilterConfig{};
      for (auto f = it->begin(); f != it->end(); ++f)
        if (!known.contains(f.key())) throw InvalidArgument("unknown key 'filters." + f.key() + "'");
      it->get_to(c.filters);
    } else if (it.key() == "train") {
      knobs_from_json(train_knobs(), *it, c, "train", removed_train_knobs());
    } else {
      throw InvalidArgument("unknown table '" + it.key() + "'");
    }
  }
}

TrainConfig read_train_config(const std::string& path) {
  const nlohmann::json j = read_toml_file(path);
  TrainConfig c;
  try {
    j.get_to(c);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidArgument(path + ": " + e.what());
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(path + ": " + e.what());
  }
  return c;
}

}  // namespace motion
