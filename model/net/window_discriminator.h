#pragma once
// A discriminator on windows of motion (not in the paper, which judges one pose): it scores a
// sequence of K normalised poses, so it can see what one pose cannot, such as limbs that flail
// or a gait that stops alternating (docs/MODEL.md, session 5). Training only: the generator never
// runs it, so its weights live in trainer.pt, not in the model's weights.pt.
#include <torch/torch.h>

namespace motion {

struct WindowDiscriminatorImpl : torch::nn::Module {
  // dim: features per pose; width: channels of the temporal convolutions.
  WindowDiscriminatorImpl(int dim, int width = 128);
  // poses: (B, K, D), K >= 2. Returns (B, 1) raw scores (least squares: real 1, generated 0).
  torch::Tensor forward(const torch::Tensor& poses);
  torch::nn::Sequential net{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(WindowDiscriminator);

}  // namespace motion
