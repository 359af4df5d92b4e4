// Equations 9-13 against values computed by hand.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "model/train/losses.h"

namespace motion {
namespace {

TEST(Losses, TemporalIsMseOverModelledChannels) {
  auto pred = torch::tensor({{1.0f, 2.0f, 3.0f}, {0.0f, 0.0f, 0.0f}});
  auto target = torch::tensor({{0.0f, 2.0f, 5.0f}, {1.0f, 1.0f, 9.0f}});
  // All channels: (1 + 0 + 4 + 1 + 1 + 81) / 6.
  EXPECT_NEAR(temporal_loss(pred, target, torch::ones({3})).item<float>(), 88.0 / 6, 1e-5);
  // Channel 2 constant (not modelled): (1 + 0 + 1 + 1) / 4.
  EXPECT_NEAR(temporal_loss(pred, target, torch::tensor({1.0f, 1.0f, 0.0f})).item<float>(), 0.75, 1e-6);
}

TEST(Losses, KlIsBatchMeanOfSummedTerms) {
  auto mu = torch::tensor({{0.0f, 1.0f}, {2.0f, 0.0f}});
  auto logvar = torch::tensor({{0.0f, std::log(2.0f)}, {0.0f, 0.0f}});
  // Sample 1: -1/2 [(1 + 0 - 0 - 1) + (1 + ln 2 - 1 - 2)] = 1 - ln(2)/2; sample 2: -1/2 (1 - 4 - 1) = 2.
  const double expected = ((1 - std::log(2.0) / 2) + 2.0) / 2;
  EXPECT_NEAR(kl_loss(mu, logvar).item<float>(), expected, 1e-5);
  // Free bits floor each latent dimension's batch-mean KL: dim 0 (0 + 2) / 2, dim 1 (1 - ln(2)/2 + 0) / 2.
  const double d0 = (0.0 + 2.0) / 2;
  const double d1 = (-0.5 * (1 + std::log(2.0) - 1 - 2) + 0.0) / 2;
  EXPECT_NEAR(kl_loss(mu, logvar, 1.5).item<float>(), std::max(d0, 1.5) + std::max(d1, 1.5), 1e-5);
  EXPECT_NEAR(kl_loss(mu, logvar, 0.1).item<float>(), d0 + d1, 1e-5);
}

TEST(Losses, KlOfPosteriorAgainstALearnedPrior) {
  auto q_mu = torch::tensor({{0.0f, 1.0f}, {2.0f, 0.0f}});
  auto q_logvar = torch::tensor({{0.0f, std::log(2.0f)}, {0.0f, 0.0f}});
  // Against N(0, 1) it is the standard term.
  EXPECT_NEAR(kl_loss(q_mu, q_logvar, torch::zeros({2, 2}), torch::zeros({2, 2})).item<float>(),
              kl_loss(q_mu, q_logvar).item<float>(), 1e-6);
  // Against itself: nothing.
  EXPECT_NEAR(kl_loss(q_mu, q_logvar, q_mu, q_logvar).item<float>(), 0, 1e-7);
  // One dimension, q = N(1, 1), p = N(0, 4): 1/2 (ln 4 - 0 + (1 + 1) / 4 - 1) = ln(2) - 1/4.
  EXPECT_NEAR(kl_loss(torch::ones({1, 1}), torch::zeros({1, 1}), torch::zeros({1, 1}),
                      torch::full({1, 1}, std::log(4.0f))).item<float>(),
              std::log(2.0) - 0.25, 1e-6);
}

TEST(Losses, DiscriminatorIsMeanOfTwoMses) {
  auto real = torch::tensor({{0.9f}, {0.5f}});
  auto fake = torch::tensor({{0.2f}, {0.4f}});
  // ((0.01 + 0.25) / 2 + (0.04 + 0.16) / 2) / 2 = (0.13 + 0.1) / 2.
  EXPECT_NEAR(discriminator_loss(real, fake).item<float>(), 0.115, 1e-6);
}

TEST(Losses, AdversarialIsMseAgainstOne) {
  auto fake = torch::tensor({{0.2f}, {0.4f}});
  EXPECT_NEAR(adversarial_loss(fake).item<float>(), (0.64 + 0.36) / 2, 1e-6);
}

TEST(Losses, SpeedIsMseOfJointSpeeds) {
  auto generated = torch::tensor({{0.5f, 0.0f}, {1.0f, 2.0f}});
  auto real = torch::tensor({{1.0f, 0.0f}, {1.0f, 1.0f}});
  EXPECT_NEAR(speed_loss(generated, real).item<float>(), (0.25 + 0 + 0 + 1) / 4, 1e-6);
}

}  // namespace
}  // namespace motion
