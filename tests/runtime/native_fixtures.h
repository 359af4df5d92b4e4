#pragma once
// Models for the native engine's tests: tiny checkpoints of each variant trained a few steps on
// real data, and the shipped model.
#include <filesystem>
#include <string>

#include "../model/tiny_config.h"
#include "model/train/trainer.h"
#include "tests/temp_path.h"

namespace motion::testing {

inline const std::string kShippedModel = std::string(MOTION_SOURCE_DIR) + "/models/default";

// A checkpoint of `variant` (adain, none, gru, lstm) trained 3 steps, in this process's own temp dir.
// `posterior`: where training draws z from (model_config.h); the inference network is the same.
// `decoder_state`: the decoder also reads the state (model_config.h).
inline std::string tiny_model(const std::string& variant, const std::string& posterior = "pose",
                              bool decoder_state = false) {
  const std::filesystem::path dir =
      test::temp_path("native_" + variant + "_" + posterior + (decoder_state ? "_state" : ""));
  TrainConfig c = tiny_config();
  c.model.variant = parse_choice<Variant>(variant, "variant");
  c.model.posterior = parse_choice<Posterior>(posterior, "posterior");
  c.model.decoder_state = decoder_state;
  c.model.style_bound = 3;  // as the shipped model: the bounded style path runs too
  c.steps = 3;
  Trainer(c, Dataset::load(c.data)).run(dir.string(), nullptr);
  return dir.string();
}

}  // namespace motion::testing
