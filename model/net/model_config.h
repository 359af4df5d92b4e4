#pragma once
// Sizes and switches of the network (torch-free, stored in manifest.json). Defaults are the
// shipped model's; docs/MODEL.md gives the measurements behind each choice.
#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/config_knobs.h"
#include "model/data/control.h"

namespace motion {

// The network of paper table 3: adaptive blocks (the paper's), plain instance norm, or plain with
// a GRU / LSTM cell between z and the decoder.
enum class Variant { kAdain, kNone, kGru, kLstm };
// Statistics of the style input: per joint (eq. 3-4) or one mean / std over the whole pose.
enum class StyleStats { kJoint, kPose };
// A root feature read from the state like every feature, or only predicted (output).
enum class RootMode { kState, kOutput };
// Where training draws z from: the encoder of the current state, the paper's reading (pose), or a
// posterior encoder that also reads the next pose, with the current-state encoder as a learned
// prior p(z | x_t, x_t-1) fitted to it by KL(q || p) (transition; docs/MODEL.md "Model v3").
// Inference is the same either way: z from the current-state encoder and the session's noise.
enum class Posterior { kPose, kTransition };

template <>
struct Choices<Variant> {
  static constexpr std::array<const char*, 4> names{"adain", "none", "gru", "lstm"};
};
template <>
struct Choices<StyleStats> {
  static constexpr std::array<const char*, 2> names{"joint", "pose"};
};
template <>
struct Choices<Posterior> {
  static constexpr std::array<const char*, 2> names{"pose", "transition"};
};
template <>
struct Choices<RootMode> {
  static constexpr std::array<const char*, 2> names{"state", "output"};
};

struct ModelConfig {
  Variant variant = Variant::kAdain;  // paper table 3
  int latent = 32;                   // size of z
  std::vector<int> encoder_channels = {32, 48, 64, 96, 128};        // the 5 downsampling blocks
  std::vector<int> decoder_channels = {96, 96, 64, 64, 48, 48, 32};  // the 7 adaptive blocks
  int decoder_length = 3;            // positions of the signal z is projected to (>= 2)
  int recurrent_hidden = 128;        // gru/lstm hidden size
  std::vector<int> discriminator_hidden = {128, 64};
  bool previous_pose = true;         // encoder reads x_t and x_t - x_t-1 (session = two poses)
  bool residual = true;              // x_hat_t+1 = x_t + decoder output
  StyleStats style_stats = StyleStats::kJoint;
  // When > 0, the style input is squashed to bound * tanh(s / bound) (normalised units) before its
  // statistics are taken: with style = the current pose, sigma_hat grows with the pose, so an
  // unbounded style path feeds the pose back multiplicatively (docs/MODEL.md, "Deviations from
  // the paper").
  double style_bound = 0;
  // The root's path (heading change and planar displacement, features 4-6): state reads it
  // from x_t and x_t-1 like every feature (and, residual, adds to it); output only predicts it:
  // zeroed in the input and the style, predicted absolutely, so a drift of the turn rate is not
  // fed back and integrated (docs/MODEL.md, "Deviations from the paper"). Weights are the same
  // shape either way, so a resumed run may switch it.
  RootMode root_path = RootMode::kState;
  // The root's height (feature 0), the same two readings: output predicts it from the body (and
  // the latent) without reading it, so it cannot random-walk away from the legs' reach.
  RootMode root_height = RootMode::kState;
  Posterior posterior = Posterior::kPose;
  // The decoder also reads the state it steps from (the encoder's input, x_t and x_t - x_t-1):
  // flattened beside z into its projection, and per joint beside the last block's channels into
  // its head, as the decoders of Motion VAEs read the pose. Off, the paper's decoder sees the
  // state only through z and the style's per-joint statistics (docs/MODEL.md "Model v3").
  bool decoder_state = false;
  // Conditioned on the root's desired future (control.h): the prior (the current-state encoder)
  // and the posterior read it beside their flattened features, the decoder beside z. Training
  // reads the real clip's future, a session its steering.
  bool control = false;
  // With control: the styles the control also reads, one-hot (a take's IndexRow::style in
  // training, all zero for a take of another style; a session's Control.motion_style).
  std::vector<std::string> motion_styles;
  // Inference: how fast a session's desired future turns to its target (0.25 s: a 90-degree
  // command within 10 degrees in 2.5 s, docs/MODEL.md "Control"; 0.5 s took 4-6 s).
  double control_halflife = 0.25;

  int control_size() const { return control ? kControlSize + static_cast<int>(motion_styles.size()) : 0; }
  // Width of a step's latent input: z's noise (latent), then the control (control_size).
  int step_latent() const { return latent + control_size(); }

  bool recurrent() const { return variant == Variant::kGru || variant == Variant::kLstm; }
  // Floats of recurrent state per session: gru h, lstm h and c; 0 for adain/none.
  int state_size() const {
    return variant == Variant::kGru ? recurrent_hidden : variant == Variant::kLstm ? 2 * recurrent_hidden : 0;
  }
  // Throws InvalidArgument naming the bad field.
  void validate() const;
};

// The [model] table's knobs (config_knobs.h); root_path and root_height may change on --resume
// (the weights have the same shapes either way), the rest may not.
const std::vector<Knob<ModelConfig>>& model_knobs();
void to_json(nlohmann::json& j, const ModelConfig& c);
void from_json(const nlohmann::json& j, ModelConfig& c);  // missing keys keep their defaults

}  // namespace motion
