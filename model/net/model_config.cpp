#include "model/net/model_config.h"

#include <fmt/format.h>

#include "model/data/error.h"

namespace motion {

void ModelConfig::validate() const {
  auto fail = [](const std::string& m) { throw InvalidArgument("model config: " + m); };
  if (variant != "adain" && variant != "none" && variant != "gru" && variant != "lstm")
    fail(fmt::format("variant '{}' is not one of adain, none, gru, lstm", variant));
  if (latent < 1 || latent > 4096) fail(fmt::format("latent {} out of range [1, 4096]", latent));
  if (encoder_channels.size() != 5)
    fail(fmt::format("encoder_channels needs 5 values (one per downsampling block), got {}",
                     encoder_channels.size()));
  if (decoder_channels.size() != 7)
    fail(fmt::format("decoder_channels needs 7 values (one per adaptive block), got {}",
                     decoder_channels.size()));
  for (int c : encoder_channels)
    if (c < 1 || c > 4096) fail(fmt::format("encoder channel width {} out of range", c));
  for (int c : decoder_channels)
    if (c < 1 || c > 4096) fail(fmt::format("decoder channel width {} out of range", c));
  if (decoder_length < 2 || decoder_length > 64)
    fail(fmt::format("decoder_length {} out of range [2, 64] (instance norm needs >= 2)",
                     decoder_length));
  if (recurrent_hidden < 1 || recurrent_hidden > 4096)
    fail(fmt::format("recurrent_hidden {} out of range", recurrent_hidden));
  if (discriminator_hidden.empty()) fail("discriminator_hidden is empty");
  for (int c : discriminator_hidden)
    if (c < 1 || c > 4096) fail(fmt::format("discriminator width {} out of range", c));
  if (style_stats != "joint" && style_stats != "pose")
    fail(fmt::format("style_stats '{}' is not joint or pose", style_stats));
  if (discriminator_input != "pose" && discriminator_input != "motion")
    fail(fmt::format("discriminator_input '{}' is not pose or motion", discriminator_input));
  if (root_path != "state" && root_path != "output")
    fail(fmt::format("root_path '{}' is not state or output", root_path));
  if (root_height != "state" && root_height != "output")
    fail(fmt::format("root_height '{}' is not state or output", root_height));
  if (!(style_bound >= 0 && style_bound <= 100))
    fail(fmt::format("style_bound {} out of range [0, 100]", style_bound));
  if (condition_size < 1 || condition_size > 4096)
    fail(fmt::format("condition_size {} out of range [1, 4096]", condition_size));
}

void to_json(nlohmann::json& j, const ModelConfig& c) {
  j = {{"variant", c.variant},
       {"latent", c.latent},
       {"encoder_channels", c.encoder_channels},
       {"decoder_channels", c.decoder_channels},
       {"decoder_length", c.decoder_length},
       {"recurrent_hidden", c.recurrent_hidden},
       {"discriminator_hidden", c.discriminator_hidden},
       {"previous_pose", c.previous_pose},
       {"residual", c.residual},
       {"style_stats", c.style_stats},
       {"conditional", c.conditional},
       {"condition_size", c.condition_size},
       {"discriminator_input", c.discriminator_input},
       {"style_bound", c.style_bound},
       {"root_path", c.root_path}, {"root_height", c.root_height}};
}

void from_json(const nlohmann::json& j, ModelConfig& c) {
  auto get = [&](const char* key, auto& field) {
    if (j.contains(key)) j.at(key).get_to(field);
  };
  get("variant", c.variant);
  get("latent", c.latent);
  get("encoder_channels", c.encoder_channels);
  get("decoder_channels", c.decoder_channels);
  get("decoder_length", c.decoder_length);
  get("recurrent_hidden", c.recurrent_hidden);
  get("discriminator_hidden", c.discriminator_hidden);
  get("previous_pose", c.previous_pose);
  get("residual", c.residual);
  get("style_stats", c.style_stats);
  get("conditional", c.conditional);
  get("condition_size", c.condition_size);
  get("discriminator_input", c.discriminator_input);
  get("style_bound", c.style_bound);
  get("root_path", c.root_path);
  get("root_height", c.root_height);
}

}  // namespace motion
