#pragma once
// Models for the native engine's tests: tiny checkpoints of each variant trained a few steps on
// real data, and the shipped model.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "../model/tiny_config.h"
#include "model/generate/generator.h"
#include "model/train/trainer.h"
#include "tests/temp_path.h"

namespace motion::testing {

inline const std::string kShippedModel = std::string(MOTION_SOURCE_DIR) + "/models/default";

// A checkpoint of `variant` (adain, none, gru, lstm) trained 3 steps, in this process's own temp dir.
// `posterior`: where training draws z from (model_config.h); the inference network is the same.
// `decoder_state`: the decoder also reads the state; `control`: conditioned on the root's
// desired future (model_config.h).
inline std::string tiny_model(const std::string& variant, const std::string& posterior = "pose",
                              bool decoder_state = false, bool control = false) {
  const std::filesystem::path dir = test::temp_path("native_" + variant + "_" + posterior +
                                                    (decoder_state ? "_state" : "") + (control ? "_control" : ""));
  TrainConfig c = tiny_config();
  c.model.variant = parse_choice<Variant>(variant, "variant");
  c.model.posterior = parse_choice<Posterior>(posterior, "posterior");
  c.model.decoder_state = decoder_state;
  c.model.control = control;
  c.model.style_bound = 3;  // as the shipped model: the bounded style path runs too
  c.steps = 3;
  Trainer(c, Dataset::load(c.data)).run(dir.string(), nullptr);
  return dir.string();
}

// One step of every state in one batch.
inline void step_all(const Generator& g, std::vector<SessionState>& states, std::vector<std::vector<float>>& out) {
  std::vector<SessionState*> p;
  for (SessionState& s : states) p.push_back(&s);
  g.step(p, out);
}

// Euclidean distance of two outputs.
inline double distance(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d);
}

}  // namespace motion::testing
