#pragma once
// A tiny training setup on real data for fast tests (seconds on one core).
#include "model/train/train_config.h"

namespace motion::testing {

inline TrainConfig tiny_config(const std::string& release = "mb") {
  TrainConfig c;
  c.data.data_root = std::string(MOTION_DATA_DIR) + "/cmu";
  c.data.release = release;
  c.data.labels = {"run"};
  c.model.latent = 16;
  c.model.encoder_channels = {16, 16, 16, 16, 16};
  c.model.decoder_channels = {16, 16, 16, 16, 16, 16, 16};
  c.model.recurrent_hidden = 16;
  c.w_kl = 1e-4;
  c.model.discriminator_hidden = {16};
  c.batch = 16;
  c.steps = 20;
  c.threads = 1;
  c.val_every = 0;
  c.log_every = 10;
  return c;
}

}  // namespace motion::testing
