#include "model/net/model_config.h"

#include <fmt/format.h>

#include "model/data/error.h"

namespace motion {

const std::vector<Knob<ModelConfig>>& model_knobs() {
  using C = ModelConfig;
  static const std::vector<Knob<C>> table = {
      knob("variant", &C::variant, "adain | none | gru | lstm (paper table 3)").run_scope(),
      knob("latent", &C::latent, "latent size").run_scope().range(1, 4096),
      knob("encoder_channels", &C::encoder_channels, "widths of the 5 downsampling blocks").run_scope(),
      knob("decoder_channels", &C::decoder_channels, "widths of the 7 adaptive blocks").run_scope(),
      knob("decoder_length", &C::decoder_length,
           "positions of the signal z is projected to (instance norm needs >= 2)")
          .run_scope().range(2, 64),
      knob("recurrent_hidden", &C::recurrent_hidden, "gru/lstm hidden size").run_scope().range(1, 4096),
      knob("discriminator_hidden", &C::discriminator_hidden, "widths of the discriminator's layers").run_scope(),
      knob("previous_pose", &C::previous_pose, "encoder also reads x_t - x_t-1 (true/false)").run_scope(),
      knob("residual", &C::residual, "x_hat = x_t + decoder output (true/false)").run_scope(),
      knob("style_stats", &C::style_stats, "style statistics: joint | pose").run_scope(),
      knob("style_bound", &C::style_bound, "squash the style input to b * tanh(s / b) (0: off)")
          .run_scope().range(0, 100),
      knob("root_path", &C::root_path,
           "state (the root's heading change and displacement are read and added to, like every "
           "feature) | output (only predicted); may change on --resume"),
      knob("root_height", &C::root_height,
           "state (the root's height is read and added to) | output (only predicted, from the "
           "body); may change on --resume"),
      knob("posterior", &C::posterior,
           "pose (training draws z from the encoder of the current state) | transition (from a "
           "posterior that also reads x_t+1; the current-state encoder is its learned prior)")
          .run_scope(),
      knob("decoder_state", &C::decoder_state,
           "the decoder also reads x_t and x_t - x_t-1 (beside z in its projection, per joint in "
           "its head) (true/false)")
          .run_scope(),
      knob("control", &C::control,
           "condition prior, posterior and decoder on the root's desired future over 1 s (true/false)")
          .run_scope(),
      knob("motion_styles", &C::motion_styles,
           "with control: styles the control also reads, one-hot (other styles' takes read zeros)")
          .run_scope(),
      knob("control_halflife", &C::control_halflife,
           "inference: half-life in seconds of a session's desired future approaching its target")
          .range(0.01, 100),
  };
  return table;
}

// Deleted after they measured worse (docs/MODEL.md, "Removed knobs"); old manifests carry them.
static const std::vector<RemovedKnob>& removed_model_knobs() {
  static const std::vector<RemovedKnob> removed = {
      {"conditional", false}, {"condition_size", 64}, {"discriminator_input", "pose"},
      {"noise_halflife", 0.0}, {"session_latent", 0}, {"session_halflife", 4.0}};
  return removed;
}

void ModelConfig::validate() const {
  auto fail = [](const std::string& m) { throw InvalidArgument("model config: " + m); };
  if (const std::string why = check_knobs(model_knobs(), *this); !why.empty()) fail(why);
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
  if (discriminator_hidden.empty()) fail("discriminator_hidden is empty");
  if (!motion_styles.empty() && !control) fail("motion_styles needs control = true");
  for (int c : discriminator_hidden)
    if (c < 1 || c > 4096) fail(fmt::format("discriminator width {} out of range", c));
}

void to_json(nlohmann::json& j, const ModelConfig& c) { j = knobs_to_json(model_knobs(), c); }

void from_json(const nlohmann::json& j, ModelConfig& c) {
  knobs_from_json(model_knobs(), j, c, "model", removed_model_knobs());
}

}  // namespace motion
