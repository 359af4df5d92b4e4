#include "model/train/losses.h"

namespace motion {

torch::Tensor temporal_loss(const torch::Tensor& predicted, const torch::Tensor& target,
                            const torch::Tensor& mask) {
  auto squared = (predicted - target).pow(2) * mask;
  return squared.sum() / (mask.sum() * predicted.size(0));
}

torch::Tensor kl_loss(const torch::Tensor& mu, const torch::Tensor& logvar, double free_bits) {
  auto per_dim = -0.5 * (1 + logvar - mu.pow(2) - logvar.exp());  // (B, latent)
  if (free_bits <= 0) return per_dim.sum(1).mean();
  return per_dim.mean(0).clamp_min(free_bits).sum();
}

torch::Tensor kl_loss(const torch::Tensor& q_mu, const torch::Tensor& q_logvar, const torch::Tensor& p_mu,
                      const torch::Tensor& p_logvar, double free_bits) {
  auto per_dim = 0.5 * (p_logvar - q_logvar + (q_logvar.exp() + (q_mu - p_mu).pow(2)) / p_logvar.exp() - 1);
  if (free_bits <= 0) return per_dim.sum(1).mean();
  return per_dim.mean(0).clamp_min(free_bits).sum();
}

torch::Tensor speed_loss(const torch::Tensor& generated_speed, const torch::Tensor& real_speed) {
  return (generated_speed - real_speed).pow(2).mean();
}

torch::Tensor discriminator_loss(const torch::Tensor& d_real, const torch::Tensor& d_fake) {
  return ((d_real - 1).pow(2).mean() + d_fake.pow(2).mean()) / 2;
}

torch::Tensor adversarial_loss(const torch::Tensor& d_fake) { return (d_fake - 1).pow(2).mean(); }

}  // namespace motion
