#pragma once
// The building blocks of the encoder and decoder (paper figures 3 and 5; docs/MODEL.md, "Encoder",
// "Decoder", "Adaptive block").
#include <torch/torch.h>

namespace motion {

// Encoder downsampling block: Conv1d k=3 s=2 p=1, layer norm (GroupNorm, one group), LeakyReLU.
struct DownBlockImpl : torch::nn::Module {
  DownBlockImpl(int in, int out);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv1d conv{nullptr};
  torch::nn::GroupNorm norm{nullptr};
};
TORCH_MODULE(DownBlock);

// Encoder feature-extraction block: three point-wise (k=1, stride 1) convolutions with LeakyReLU
// between them, added to the input (residual path).
struct FeatureBlockImpl : torch::nn::Module {
  explicit FeatureBlockImpl(int channels);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv1d c1{nullptr}, c2{nullptr}, c3{nullptr};
};
TORCH_MODULE(FeatureBlock);

// Decoder adaptive block, equations 5-7: mu_hat = mu_s A_mu^T + b_mu, sigma_hat = sigma_s
// A_sigma^T + b_sigma, Z_hat = sigma_hat * ((Z - mu(Z)) / (sigma(Z) + eps) * gamma + beta) + mu_hat
// (statistics over positions, per sample and channel), then Conv1d k=3 and LeakyReLU. With
// `styled` false (variants none/gru/lstm) the scale and shift are skipped.
struct AdaptiveBlockImpl : torch::nn::Module {
  AdaptiveBlockImpl(int channels, int style_size, bool styled);
  // h: (B, C, L); style_mu, style_sigma: (B, style_size) (ignored when not styled).
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& style_mu,
                        const torch::Tensor& style_sigma);
  // Equation 7 alone (no convolution), for tests.
  torch::Tensor adain(const torch::Tensor& h, const torch::Tensor& style_mu,
                      const torch::Tensor& style_sigma);
  static constexpr double kEps = 1e-5;
  bool styled;
  torch::Tensor gamma, beta;
  torch::nn::Linear to_mu{nullptr}, to_sigma{nullptr};
  torch::nn::Conv1d conv{nullptr};
};
TORCH_MODULE(AdaptiveBlock);

// Decoder upsampling block: ConvTranspose1d k=3 s=2 p=1 (length 2L-1) or, for stride 1, Conv1d
// k=3 p=1 (channel change only); LeakyReLU.
struct UpBlockImpl : torch::nn::Module {
  UpBlockImpl(int in, int out, int stride);
  torch::Tensor forward(const torch::Tensor& x);
  int stride;
  torch::nn::ConvTranspose1d up{nullptr};
  torch::nn::Conv1d conv{nullptr};
};
TORCH_MODULE(UpBlock);

inline torch::Tensor leaky(const torch::Tensor& x) { return torch::leaky_relu(x, 0.2); }

}  // namespace motion
