#include "model/train/train_config.h"

#include <set>

#include <fmt/format.h>

#include "model/data/error.h"
#include "model/data/toml_file.h"

namespace motion {

void TrainConfig::validate() const {
  auto fail = [](const std::string& m) { throw InvalidArgument("train config: " + m); };
  model.validate();
  filters.validate();
  if (batch < 1 || batch > 65536) fail(fmt::format("batch {} out of range [1, 65536]", batch));
  if (steps < 0) fail(fmt::format("steps {} is negative", steps));
  if (!(lr_vae > 0 && lr_vae < 1)) fail(fmt::format("lr_vae {} out of range (0, 1)", lr_vae));
  if (!(lr_vae_final >= 0 && lr_vae_final <= lr_vae))
    fail(fmt::format("lr_vae_final {} out of range [0, lr_vae {}]", lr_vae_final, lr_vae));
  if (!(lr_disc > 0 && lr_disc < 1)) fail(fmt::format("lr_disc {} out of range (0, 1)", lr_disc));
  if (!(weight_decay >= 0)) fail("weight_decay is negative");
  if (!(w_t >= 0 && w_kl >= 0 && w_d >= 0 && w_speed >= 0 && w_accel >= 0 && w_window >= 0))
    fail("loss weights w_t, w_kl, w_d, w_speed, w_accel, w_window must be >= 0");
  if (w_window > 0 && rollout < 2) fail("w_window needs rollout >= 2 (a window of generated poses)");
  if (kl_warmup < 0) fail("kl_warmup is negative");
  if (!(free_bits >= 0)) fail("free_bits is negative");
  if (!(clip_grad >= 0)) fail("clip_grad is negative");
  if (!(style_dropout >= 0 && style_dropout <= 1))
    fail(fmt::format("style_dropout {} out of range [0, 1]", style_dropout));
  if (style_mode != "ones" && style_mode != "current")
    fail(fmt::format("style_mode '{}' is not ones or current", style_mode));
  if (rollout < 1 || rollout > 64) fail(fmt::format("rollout {} out of range [1, 64]", rollout));
  if (!(input_noise >= 0)) fail("input_noise is negative");
  if (!(recovery >= 0 && recovery < 1)) fail(fmt::format("recovery {} out of range [0, 1)", recovery));
  if (recovery_pool < 1 || recovery_pool > 1 << 20)
    fail(fmt::format("recovery_pool {} out of range [1, 1048576]", recovery_pool));
  if (sampling != "frames" && sampling != "labels" && sampling != "trials")
    fail("sampling '" + sampling + "' is not frames, labels or trials");
  if (recovery_match != "all" && recovery_match != "body")
    fail("recovery_match '" + recovery_match + "' is not all or body");
  if (gan != "probability" && gan != "least_squares")
    fail("gan '" + gan + "' is not probability or least_squares");
  if (input_noise_mode != "independent" && input_noise_mode != "shared")
    fail("input_noise_mode '" + input_noise_mode + "' is not independent or shared");
  if (threads < 1 || threads > 256) fail(fmt::format("threads {} out of range [1, 256]", threads));
  if (val_every < 0 || checkpoint_every < 0 || log_every < 1)
    fail("val_every and checkpoint_every must be >= 0, log_every >= 1");
  try {
    parse_rotation_format(data.rotation);
  } catch (const InvalidArgument& e) {
    fail(std::string("data.") + e.what());
  }
  if (!(data.fps > 0 && data.fps <= 240)) fail(fmt::format("data.fps {} out of range", data.fps));
}

void to_json(nlohmann::json& j, const DatasetConfig& c) {
  j = {{"data_root", c.data_root}, {"index_path", c.index_path}, {"release", c.release},
       {"labels", c.labels},       {"fps", c.fps},               {"test_fraction", c.test_fraction},
       {"validation_fraction", c.validation_fraction}, {"test_subjects", c.test_subjects},
       {"validation_subjects", c.validation_subjects},
       {"exclude_subjects", c.exclude_subjects}, {"split_seed", c.split_seed}, {"mirror", c.mirror},       {"rotation", c.rotation},     {"std_floor", c.std_floor},
       {"window", c.window}};
}

template <class T>
static void get(const nlohmann::json& j, const char* key, T& field) {
  if (j.contains(key)) j.at(key).get_to(field);
}

void from_json(const nlohmann::json& j, DatasetConfig& c) {
  get(j, "data_root", c.data_root);
  get(j, "index_path", c.index_path);
  get(j, "release", c.release);
  get(j, "labels", c.labels);
  get(j, "fps", c.fps);
  get(j, "test_fraction", c.test_fraction);
  get(j, "validation_fraction", c.validation_fraction);
  get(j, "test_subjects", c.test_subjects);
  get(j, "validation_subjects", c.validation_subjects);
  get(j, "exclude_subjects", c.exclude_subjects);
  get(j, "split_seed", c.split_seed);
  get(j, "mirror", c.mirror);
  get(j, "rotation", c.rotation);
  get(j, "std_floor", c.std_floor);
  get(j, "window", c.window);
}

void to_json(nlohmann::json& j, const TrainConfig& c) {
  j = {{"data", c.data},
       {"model", c.model},
       {"filters", c.filters},
       {"train",
        {{"batch", c.batch},
         {"steps", c.steps},
         {"lr_vae", c.lr_vae},
         {"lr_vae_final", c.lr_vae_final},
         {"lr_disc", c.lr_disc},
         {"weight_decay", c.weight_decay},
         {"w_t", c.w_t},
         {"w_kl", c.w_kl},
         {"w_d", c.w_d},
         {"w_speed", c.w_speed},
         {"w_accel", c.w_accel},
         {"w_window", c.w_window},
         {"gan", c.gan},
         {"kl_warmup", c.kl_warmup},
         {"free_bits", c.free_bits},
         {"clip_grad", c.clip_grad},
         {"style_dropout", c.style_dropout},
         {"style_mode", c.style_mode},
         {"rollout", c.rollout},
         {"sampling", c.sampling},
         {"recovery", c.recovery},
         {"recovery_pool", c.recovery_pool},
         {"recovery_chain", c.recovery_chain},
         {"recovery_match", c.recovery_match},
         {"recovery_ignore", c.recovery_ignore},
         {"input_noise", c.input_noise},
         {"input_noise_mode", c.input_noise_mode},
         {"seed", c.seed},
         {"threads", c.threads},
         {"val_every", c.val_every},
         {"checkpoint_every", c.checkpoint_every},
         {"log_every", c.log_every}}}};
}

void from_json(const nlohmann::json& j, TrainConfig& c) {
  if (j.contains("data")) j.at("data").get_to(c.data);
  if (j.contains("model")) j.at("model").get_to(c.model);
  if (j.contains("filters")) j.at("filters").get_to(c.filters);
  if (!j.contains("train")) return;
  const auto& t = j.at("train");
  get(t, "batch", c.batch);
  get(t, "steps", c.steps);
  get(t, "lr_vae", c.lr_vae);
  get(t, "lr_vae_final", c.lr_vae_final);
  get(t, "lr_disc", c.lr_disc);
  get(t, "weight_decay", c.weight_decay);
  get(t, "w_t", c.w_t);
  get(t, "w_kl", c.w_kl);
  get(t, "w_d", c.w_d);
  get(t, "w_speed", c.w_speed);
  get(t, "w_accel", c.w_accel);
  get(t, "w_window", c.w_window);
  get(t, "gan", c.gan);
  get(t, "kl_warmup", c.kl_warmup);
  get(t, "free_bits", c.free_bits);
  get(t, "clip_grad", c.clip_grad);
  get(t, "style_dropout", c.style_dropout);
  get(t, "style_mode", c.style_mode);
  get(t, "rollout", c.rollout);
  get(t, "sampling", c.sampling);
  get(t, "recovery", c.recovery);
  get(t, "recovery_pool", c.recovery_pool);
  get(t, "recovery_chain", c.recovery_chain);
  get(t, "recovery_match", c.recovery_match);
  get(t, "recovery_ignore", c.recovery_ignore);
  get(t, "input_noise", c.input_noise);
  get(t, "input_noise_mode", c.input_noise_mode);
  get(t, "seed", c.seed);
  get(t, "threads", c.threads);
  get(t, "val_every", c.val_every);
  get(t, "checkpoint_every", c.checkpoint_every);
  get(t, "log_every", c.log_every);
}

// Every key of `given` must exist in `known` (the JSON of a default config), recursively.
static void check_keys(const nlohmann::json& given, const nlohmann::json& known,
                       const std::string& path, const std::string& where) {
  for (auto it = given.begin(); it != given.end(); ++it) {
    const std::string key = path.empty() ? it.key() : path + "." + it.key();
    if (!known.contains(it.key())) throw InvalidArgument(where + ": unknown key '" + key + "'");
    if (it->is_object()) check_keys(*it, known.at(it.key()), key, where);
  }
}

TrainConfig read_train_config(const std::string& path) {
  const nlohmann::json j = read_toml_file(path);
  check_keys(j, nlohmann::json(TrainConfig{}), "", path);
  TrainConfig c;
  try {
    j.get_to(c);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidArgument(path + ": " + e.what());
  }
  return c;
}

}  // namespace motion
