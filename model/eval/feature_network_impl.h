#pragma once
// The torch module behind FeatureNetwork; only the eval .cpp files include this.
#include <torch/torch.h>

#include "model/eval/feature_network.h"

namespace motion::eval {

struct FeatureModuleImpl : torch::nn::Module {
  FeatureModuleImpl(const FeatureNetworkConfig& c)
      : gru(register_module("gru", torch::nn::GRU(torch::nn::GRUOptions(c.joints * 3, c.hidden)
                                                        .num_layers(c.layers)
                                                        .batch_first(true)))),
        feature(register_module("feature", torch::nn::Linear(c.hidden, c.feature_dim))),
        classify(register_module("classify",
                                 torch::nn::Linear(c.feature_dim, static_cast<int64_t>(c.labels.size())))) {}

  // windows: (B, T, joints * 3) -> the 30-d tanh feature of the last GRU output.
  torch::Tensor features(const torch::Tensor& windows) {
    auto out = std::get<0>(gru->forward(windows));
    return torch::tanh(feature->forward(out.select(1, out.size(1) - 1)));
  }
  torch::Tensor logits(const torch::Tensor& windows) { return classify->forward(features(windows)); }

  torch::nn::GRU gru;
  torch::nn::Linear feature, classify;
};
TORCH_MODULE(FeatureModule);

struct FeatureNetwork::Impl {
  FeatureModule module = nullptr;
};

// (count, length, joints * 3) float tensor of windows [begin, end), a view-free copy.
torch::Tensor window_tensor(const WindowSet& windows, int begin, int end);

}  // namespace motion::eval
