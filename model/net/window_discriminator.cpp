#include "model/net/window_discriminator.h"

namespace motion {

namespace nn = torch::nn;

WindowDiscriminatorImpl::WindowDiscriminatorImpl(int dim, int width) {
  // Poses and their frame-to-frame steps (2D channels) over time; with three stride-2
  // convolutions each output sees 17 frames (the whole 16-frame training rollout, about half a
  // walking cycle at 30 fps); the mean over time makes the score independent of K.
  auto leaky = [] { return nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(0.2)); };
  net = register_module(
      "net", nn::Sequential(nn::Conv1d(nn::Conv1dOptions(2 * dim, width, 3).padding(1)), leaky(),
                            nn::Conv1d(nn::Conv1dOptions(width, width, 3).stride(2).padding(1)), leaky(),
                            nn::Conv1d(nn::Conv1dOptions(width, width, 3).stride(2).padding(1)), leaky(),
                            nn::Conv1d(nn::Conv1dOptions(width, width, 3).stride(2).padding(1)), leaky()));
  head = register_module("head", nn::Linear(width, 1));
}

torch::Tensor WindowDiscriminatorImpl::forward(const torch::Tensor& poses) {
  TORCH_CHECK(poses.dim() == 3 && poses.size(1) >= 2, "window discriminator: poses must be (B, K >= 2, D)");
  const auto steps = poses.narrow(1, 1, poses.size(1) - 1) - poses.narrow(1, 0, poses.size(1) - 1);
  // The first pose has no step before it: its step channel is zero.
  const auto x = torch::cat({poses, torch::cat({torch::zeros_like(poses.narrow(1, 0, 1)), steps}, 1)}, 2);
  return head(net->forward(x.transpose(1, 2)).mean(2));
}

}  // namespace motion
