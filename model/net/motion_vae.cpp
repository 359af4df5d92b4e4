#include "model/net/motion_vae.h"

#include <string>

#include "model/data/error.h"
#include "model/data/features.h"

namespace motion {

namespace nn = torch::nn;

static int down_length(int length) { return (length - 1) / 2 + 1; }  // k=3 s=2 p=1

EncoderImpl::EncoderImpl(const ModelConfig& c, int in_channels, int positions, int out_size, int extra) {
  int channels = in_channels, length = positions;
  for (int i = 0; i < 5; ++i) {
    down.push_back(register_module("down" + std::to_string(i),
                                   DownBlock(channels, c.encoder_channels[i])));
    channels = c.encoder_channels[i];
    features.push_back(register_module("features" + std::to_string(i), FeatureBlock(channels)));
    length = down_length(length);
    lengths.push_back(length);
  }
  mu = register_module("mu", nn::Linear(channels * length + extra, out_size));
  logvar = register_module("logvar", nn::Linear(channels * length + extra, out_size));
}

std::pair<torch::Tensor, torch::Tensor> EncoderImpl::forward(const torch::Tensor& x, const torch::Tensor& extra) {
  auto h = x;
  for (size_t i = 0; i < down.size(); ++i) h = features[i](down[i](h));
  h = h.flatten(1);
  if (extra.defined()) h = torch::cat({h, extra}, 1);
  return {mu(h), logvar(h)};
}

DecoderImpl::DecoderImpl(const ModelConfig& c, int input_size, int width, int positions_,
                         int style_size, int state_channels)
    : positions(positions_) {
  // Stride-2 upsampling where needed to reach P, placed last so the cheap short signals come first.
  int doublings = 0;
  for (int length = c.decoder_length; length < positions; length = 2 * length - 1) ++doublings;
  if (doublings > 6)
    throw InvalidArgument("model config: decoder_length " + std::to_string(c.decoder_length) +
                          " cannot reach " + std::to_string(positions) +
                          " positions with 6 upsampling blocks");
  const bool styled = c.variant == Variant::kAdain;
  int length = c.decoder_length;
  project = register_module("project",
                            nn::Linear(input_size + state_channels * positions,
                                       c.decoder_channels[0] * c.decoder_length));
  for (int i = 0; i < 7; ++i) {
    lengths.push_back(length);
    adaptive.push_back(register_module("adaptive" + std::to_string(i),
                                       AdaptiveBlock(c.decoder_channels[i], style_size, styled)));
    if (i == 6) break;
    const int stride = i >= 6 - doublings ? 2 : 1;
    up.push_back(register_module("up" + std::to_string(i),
                                 UpBlock(c.decoder_channels[i], c.decoder_channels[i + 1], stride)));
    if (stride == 2) length = 2 * length - 1;
  }
  head = register_module(
      "head", nn::Conv1d(nn::Conv1dOptions(c.decoder_channels[6] + state_channels, width, 1)));
  torch::NoGradGuard no_grad;
  head->weight.mul_(0.1);  // start near "no change" for the residual output
  head->bias.zero_();
}

torch::Tensor DecoderImpl::forward(const torch::Tensor& z, const torch::Tensor& style_mu,
                                   const torch::Tensor& style_sigma, const torch::Tensor& state) {
  const auto input = state.defined() ? torch::cat({z, state.flatten(1)}, 1) : z;
  auto h = project(input).view({z.size(0), -1, lengths[0]});
  for (size_t i = 0; i < adaptive.size(); ++i) {
    h = adaptive[i](h, style_mu, style_sigma);
    if (i < up.size()) h = up[i](h);
  }
  h = h.narrow(2, 0, positions);
  return head(state.defined() ? torch::cat({h, state}, 1) : h);
}

DiscriminatorImpl::DiscriminatorImpl(const ModelConfig& c, int dim) {
  mlp = nn::Sequential();
  int in = dim;
  for (int width : c.discriminator_hidden) {
    mlp->push_back(nn::Linear(in, width));
    mlp->push_back(nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(0.2)));
    in = width;
  }
  mlp->push_back(nn::Linear(in, 1));
  register_module("mlp", mlp);
}

torch::Tensor DiscriminatorImpl::forward(const torch::Tensor& next) {
  return torch::sigmoid(mlp->forward(next));
}

MotionVaeImpl::MotionVaeImpl(const ModelConfig& c, const PoseShape& shape)
    : config(c), packer(shape) {
  c.validate();
  seen = torch::ones({shape.dim});
  if (c.root_path == RootMode::kOutput) seen.narrow(0, FeatureLayout::kPathBegin, FeatureLayout::kPathSize).zero_();
  if (c.root_height == RootMode::kOutput) seen[FeatureLayout::kHeight] = 0;
  const int in_channels = shape.width * (c.previous_pose ? 2 : 1);
  encoder = register_module("encoder", Encoder(c, in_channels, shape.positions, c.latent, c.control_size()));
  if (c.posterior == Posterior::kTransition)
    posterior = register_module(
        "posterior", Encoder(c, in_channels + shape.width, shape.positions, c.latent, c.control_size()));
  const int style_size = c.style_stats == StyleStats::kPose ? 1 : shape.joints;
  int decoder_input = c.latent;
  if (c.variant == Variant::kGru) {
    gru = register_module("gru", nn::GRUCell(c.latent, c.recurrent_hidden));
    decoder_input = c.recurrent_hidden;
  } else if (c.variant == Variant::kLstm) {
    lstm = register_module("lstm", nn::LSTMCell(c.latent, c.recurrent_hidden));
    decoder_input = c.recurrent_hidden;
  }
  decoder = register_module(
      "decoder", Decoder(c, decoder_input + c.control_size(), shape.width, shape.positions, style_size,
                         c.decoder_state ? in_channels : 0));
}

int MotionVaeImpl::state_size() const { return config.state_size(); }

VaeOutput MotionVaeImpl::forward(const torch::Tensor& cur, const torch::Tensor& prev,
                                 const torch::Tensor& style, const torch::Tensor& eps,
                                 const torch::Tensor& hidden, const torch::Tensor& next) {
  VaeOutput out;
  const auto seen_cur = cur * seen;
  auto input = packer.pack(seen_cur);
  if (config.previous_pose) input = torch::cat({input, packer.pack(seen_cur - prev * seen)}, 1);
  const int conditions = config.control_size();  // eps's columns after z's noise
  const auto control = conditions > 0 ? eps.narrow(1, config.latent, conditions) : torch::Tensor();
  std::tie(out.mu, out.logvar) = encoder(input, control);
  const auto noise = eps.narrow(1, 0, config.latent);
  torch::Tensor z;
  if (next.defined() && posterior) {
    std::tie(out.q_mu, out.q_logvar) =
        posterior(torch::cat({input, packer.pack(next * seen - seen_cur)}, 1), control);
    z = out.q_mu + torch::exp(0.5 * out.q_logvar) * noise;
  } else {
    z = out.mu + torch::exp(0.5 * out.logvar) * noise;
  }
  const int64_t B = cur.size(0);
  if (config.variant == Variant::kGru) {
    auto h = hidden.defined() ? hidden : torch::zeros({B, state_size()});
    out.hidden = gru(z, h);
    z = out.hidden;
  } else if (config.variant == Variant::kLstm) {
    const int64_t H = config.recurrent_hidden;
    auto state = hidden.defined() ? hidden : torch::zeros({B, state_size()});
    auto [h, c] = lstm(z, std::make_tuple(state.narrow(1, 0, H), state.narrow(1, H, H)));
    out.hidden = torch::cat({h, c}, 1);
    z = h;
  }
  if (conditions > 0) z = torch::cat({z, eps.narrow(1, config.latent, conditions)}, 1);
  const auto seen_style = style * seen;
  const auto bounded = config.style_bound > 0
                           ? config.style_bound * torch::tanh(seen_style / config.style_bound)
                           : seen_style;
  auto [style_mu, style_sigma] = packer.stats(bounded, config.style_stats == StyleStats::kPose);
  auto delta = packer.unpack(
      decoder(z, style_mu, style_sigma, config.decoder_state ? input : torch::Tensor()));
  out.next = (config.residual ? seen_cur + delta : delta) * packer.mask();
  return out;
}

double MotionVaeImpl::macs_per_frame() const {
  double macs = 0;
  for (const auto& p : named_parameters()) {
    if (p.key().find("weight") == std::string::npos || p.key().rfind("posterior.", 0) == 0) continue;
    // Each weight element is used once per output position of its layer.
    const std::string& name = p.key();
    double uses = 1;
    auto position_of = [&](const std::string& prefix, const std::vector<int>& lengths) {
      for (size_t i = 0; i < lengths.size(); ++i)
        if (name.rfind(prefix + std::to_string(i) + ".", 0) == 0) return lengths[i];
      return 0;
    };
    if (int l = position_of("encoder.down", encoder->lengths)) uses = l;
    if (int l = position_of("encoder.features", encoder->lengths)) uses = l;
    if (int l = position_of("decoder.adaptive", decoder->lengths)) uses = l;
    // An up block's convolution runs at its output positions; a transposed one (stride 2) uses
    // each weight once per input position (counting it at its output length doubled it).
    for (size_t i = 0; i < decoder->up.size(); ++i)
      if (name.rfind("decoder.up" + std::to_string(i) + ".", 0) == 0)
        uses = decoder->up[i]->stride == 2 ? decoder->lengths[i] : decoder->lengths[i + 1];
    if (name.rfind("decoder.head", 0) == 0) uses = packer.shape().positions;
    if (name.find("to_mu") != std::string::npos || name.find("to_sigma") != std::string::npos ||
        name.find(".norm.") != std::string::npos)
      uses = 1;
    macs += static_cast<double>(p.value().numel()) * uses;
  }
  return macs;
}

}  // namespace motion
