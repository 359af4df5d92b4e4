#pragma once
// The paper's network (section 3): encoder (10 blocks + mu/log-variance heads), decoder (13
// blocks alternating adaptive and upsampling), the variants of table 3, and the discriminator.
#include <vector>

#include <torch/torch.h>

#include "model/net/blocks.h"
#include "model/net/model_config.h"
#include "model/net/pose_packer.h"

namespace motion {

// Five downsampling blocks alternating with five feature-extraction blocks, then flatten and two
// Linear heads (reading `extra` inputs beside the flattened features: the control). Input
// (B, C_in, P) and (B, extra), output mu and log-variance, each (B, out_size).
struct EncoderImpl : torch::nn::Module {
  EncoderImpl(const ModelConfig& config, int in_channels, int positions, int out_size, int extra = 0);
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x, const torch::Tensor& extra = {});
  std::vector<DownBlock> down;
  std::vector<FeatureBlock> features;
  std::vector<int> lengths;  // signal length after each downsampling block
  torch::nn::Linear mu{nullptr}, logvar{nullptr};
};
TORCH_MODULE(Encoder);

// Linear projection of the decoder input to (B, C_0, decoder_length), then adaptive blocks A_0..6
// alternating with upsampling blocks U_0..5 (stride 2 where the length must grow, else 1), crop to
// P, and a k=1 head to W channels. Output (B, W, P).
struct DecoderImpl : torch::nn::Module {
  // state_channels > 0 (decoder_state): forward's `state` (B, state_channels, P) is read beside
  // z by the projection (flattened) and beside the last block's channels by the head.
  DecoderImpl(const ModelConfig& config, int input_size, int width, int positions,
              int style_size, int state_channels = 0);
  torch::Tensor forward(const torch::Tensor& z, const torch::Tensor& style_mu,
                        const torch::Tensor& style_sigma, const torch::Tensor& state = {});
  int positions;
  std::vector<int> lengths;  // signal length at each adaptive block
  torch::nn::Linear project{nullptr};
  std::vector<AdaptiveBlock> adaptive;
  std::vector<UpBlock> up;
  torch::nn::Conv1d head{nullptr};
};
TORCH_MODULE(Decoder);

// Section 3.4: an MLP on the pose x_t+1 (B, D) ending in a sigmoid: the probability (B, 1) that
// the pose is real.
struct DiscriminatorImpl : torch::nn::Module {
  DiscriminatorImpl(const ModelConfig& config, int dim);
  torch::Tensor forward(const torch::Tensor& next);
  torch::nn::Sequential mlp{nullptr};
};
TORCH_MODULE(Discriminator);

struct VaeOutput {
  torch::Tensor next;    // (B, D) predicted x_t+1, normalised features (constants zero)
  torch::Tensor mu, logvar;          // of the current-state encoder: the prior when posterior is on
  torch::Tensor q_mu, q_logvar;      // of the posterior, when it drew z (else undefined)
  torch::Tensor hidden;  // (B, state_size) recurrent state after the step; undefined if none
};

struct MotionVaeImpl : torch::nn::Module {
  MotionVaeImpl(const ModelConfig& config, const PoseShape& shape);
  // cur, prev, style: (B, D) normalised poses (style: x_t+1 in training, ones or x_t at
  // inference); eps: (B, step_latent) standard normal noise already scaled by the temperature,
  // then the control (model_config.h);
  // hidden: (B, state_size) or undefined (zeros) for gru/lstm, ignored otherwise. `next`: the
  // real x_t+1 (training) from which a posterior = transition model draws z; undefined: z from
  // the current-state encoder, as at inference.
  VaeOutput forward(const torch::Tensor& cur, const torch::Tensor& prev,
                    const torch::Tensor& style, const torch::Tensor& eps,
                    const torch::Tensor& hidden = {}, const torch::Tensor& next = {});
  int state_size() const;  // floats of recurrent state per session (0 for adain/none)
  double macs_per_frame() const;  // multiply-accumulates of one generator step (batch 1)

  ModelConfig config;
  PosePacker packer;
  torch::Tensor seen;  // (D) 1 for the features the network reads (root_path "output": not 4-6; root_height: not 0)
  Encoder encoder{nullptr};
  Encoder posterior{nullptr};  // reads x_t, x_t - x_t-1 and x_t+1 - x_t; training only, not exported
  Decoder decoder{nullptr};
  torch::nn::GRUCell gru{nullptr};
  torch::nn::LSTMCell lstm{nullptr};
};
TORCH_MODULE(MotionVae);

}  // namespace motion
