#include "model/net/blocks.h"

namespace motion {

namespace nn = torch::nn;

DownBlockImpl::DownBlockImpl(int in, int out) {
  conv = register_module("conv", nn::Conv1d(nn::Conv1dOptions(in, out, 3).stride(2).padding(1)));
  norm = register_module("norm", nn::GroupNorm(nn::GroupNormOptions(1, out)));
}

torch::Tensor DownBlockImpl::forward(const torch::Tensor& x) { return leaky(norm(conv(x))); }

FeatureBlockImpl::FeatureBlockImpl(int channels) {
  c1 = register_module("c1", nn::Conv1d(nn::Conv1dOptions(channels, channels, 1)));
  c2 = register_module("c2", nn::Conv1d(nn::Conv1dOptions(channels, channels, 1)));
  c3 = register_module("c3", nn::Conv1d(nn::Conv1dOptions(channels, channels, 1)));
}

torch::Tensor FeatureBlockImpl::forward(const torch::Tensor& x) {
  return leaky(x + c3(leaky(c2(leaky(c1(x))))));
}

AdaptiveBlockImpl::AdaptiveBlockImpl(int channels, int style_size, bool styled_)
    : styled(styled_) {
  gamma = register_parameter("gamma", torch::ones({channels}));
  beta = register_parameter("beta", torch::zeros({channels}));
  if (styled) {
    to_mu = register_module("to_mu", nn::Linear(style_size, channels));
    to_sigma = register_module("to_sigma", nn::Linear(style_size, channels));
    // Start as the identity scale: sigma_hat = 1 + small, so early training is not multiplied
    // by a random near-zero gain.
    torch::NoGradGuard no_grad;
    to_sigma->bias.fill_(1.0);
  }
  conv = register_module("conv",
                         nn::Conv1d(nn::Conv1dOptions(channels, channels, 3).padding(1)));
}

torch::Tensor AdaptiveBlockImpl::adain(const torch::Tensor& h, const torch::Tensor& style_mu,
                                       const torch::Tensor& style_sigma) {
  auto mean = h.mean(2, true);
  auto sd = (h - mean).pow(2).mean(2, true).clamp_min(1e-12).sqrt();
  auto normed = (h - mean) / (sd + kEps) * gamma.view({1, -1, 1}) + beta.view({1, -1, 1});
  if (!styled) return normed;
  auto mu_hat = to_mu(style_mu).unsqueeze(2);
  auto sigma_hat = to_sigma(style_sigma).unsqueeze(2);
  return sigma_hat * normed + mu_hat;
}

torch::Tensor AdaptiveBlockImpl::forward(const torch::Tensor& h, const torch::Tensor& style_mu,
                                         const torch::Tensor& style_sigma) {
  return leaky(conv(adain(h, style_mu, style_sigma)));
}

UpBlockImpl::UpBlockImpl(int in, int out, int stride_) : stride(stride_) {
  if (stride == 2)
    up = register_module("up", nn::ConvTranspose1d(
                                   nn::ConvTranspose1dOptions(in, out, 3).stride(2).padding(1)));
  else
    conv = register_module("conv", nn::Conv1d(nn::Conv1dOptions(in, out, 3).padding(1)));
}

torch::Tensor UpBlockImpl::forward(const torch::Tensor& x) {
  return leaky(stride == 2 ? up(x) : conv(x));
}

}  // namespace motion
