#pragma once
// The losses of paper section 3.5, equations 8-13.
#include <torch/torch.h>

namespace motion {

// Eq. 12: mean squared error over the modelled channels (mask (D): 1 modelled, 0 constant).
torch::Tensor temporal_loss(const torch::Tensor& predicted, const torch::Tensor& target,
                            const torch::Tensor& mask);
// Eq. 13: batch mean of -1/2 sum_j (1 + log sigma_j^2 - mu_j^2 - sigma_j^2). With free_bits > 0
// each latent dimension's batch-mean KL is floored at free_bits nats (a lever, off by default).
torch::Tensor kl_loss(const torch::Tensor& mu, const torch::Tensor& logvar, double free_bits = 0);
// KL(q || p) of two diagonal Gaussians, the posterior q against the learned prior p, the same
// batch mean and free-bits floor.
torch::Tensor kl_loss(const torch::Tensor& q_mu, const torch::Tensor& q_logvar, const torch::Tensor& p_mu,
                      const torch::Tensor& p_logvar, double free_bits = 0);
// Joint-speed matching (not in the paper): MSE between generated and real per-joint speeds, each
// (B, J): the root mean square of the joint's feature change over one step (PosePacker::rms);
// the acceleration term passes the change of that step instead.
torch::Tensor speed_loss(const torch::Tensor& generated_speed, const torch::Tensor& real_speed);
// Eq. 9-11: (MSE(d(real), 1) + MSE(d(fake), 0)) / 2; pass d(fake) of a detached fake.
torch::Tensor discriminator_loss(const torch::Tensor& d_real, const torch::Tensor& d_fake);
// The generator's adversarial term: MSE(d(fake), 1).
torch::Tensor adversarial_loss(const torch::Tensor& d_fake);

}  // namespace motion
