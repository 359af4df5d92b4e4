// Tensor shapes of every block (default and non-default configs) and equation 7 by hand.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "model/data/error.h"
#include "model/data/features.h"
#include "model/net/motion_vae.h"

namespace motion {
namespace {

// The mb layout: root with 7 features, 30 joints with 3 rotations; a few constant channels.
PoseShape mb_shape() {
  std::vector<int> joint_of(7, 0);
  for (int j = 1; j <= 30; ++j) joint_of.insert(joint_of.end(), 3, j);
  std::vector<bool> constant(joint_of.size(), false);
  constant[7] = constant[8] = constant[9] = true;
  return PoseShape::make(joint_of, constant);
}

// The mb layout with 6-D joint rotations (the shipped default): 30 joints with 6 features.
PoseShape mb_6d_shape() {
  std::vector<int> joint_of(7, 0);
  for (int j = 1; j <= 30; ++j) joint_of.insert(joint_of.end(), 6, j);
  return PoseShape::make(joint_of, std::vector<bool>(joint_of.size(), false));
}

// The shipped daz layout: 42 joints with 6-D rotations (W = 6, P = 2 + 42 = 44).
PoseShape daz_6d_shape() {
  std::vector<int> joint_of(7, 0);
  for (int j = 1; j <= 42; ++j) joint_of.insert(joint_of.end(), 6, j);
  return PoseShape::make(joint_of, std::vector<bool>(joint_of.size(), false));
}

// The daz layout: 43 joints.
PoseShape daz_shape() {
  std::vector<int> joint_of(7, 0);
  for (int j = 1; j <= 42; ++j) joint_of.insert(joint_of.end(), 3, j);
  return PoseShape::make(joint_of, std::vector<bool>(joint_of.size(), false));
}

TEST(PoseShape, PacksJointsIntoPositions) {
  const PoseShape s = mb_shape();
  EXPECT_EQ(s.dim, 97);
  EXPECT_EQ(s.width, 3);
  EXPECT_EQ(s.joints, 31);
  EXPECT_EQ(s.positions, 33);  // the root's 7 features take 3 positions
  PosePacker packer(s);
  auto x = torch::arange(97, torch::kFloat).unsqueeze(0);
  auto packed = packer.pack(x);
  ASSERT_EQ(packed.sizes(), (std::vector<int64_t>{1, 3, 33}));
  EXPECT_EQ(packed[0][0][2].item<float>(), 6);  // root feature 6 at position 2, channel 0
  EXPECT_EQ(packed[0][1][2].item<float>(), 0);  // padding
  EXPECT_EQ(packed[0][2][3].item<float>(), 9);  // joint 1's third feature
  EXPECT_TRUE(torch::equal(packer.unpack(packed), x));
}

TEST(PoseShape, JointStatisticsAreEquations3And4) {
  PosePacker packer(mb_shape());
  auto x = torch::randn({2, 97});
  auto [mu, sigma] = packer.stats(x, false);
  ASSERT_EQ(mu.sizes(), (std::vector<int64_t>{2, 31}));
  auto joint5 = x.narrow(1, 7 + 4 * 3, 3);
  EXPECT_NEAR(mu[1][5].item<float>(), joint5[1].mean().item<float>(), 1e-5);
  EXPECT_NEAR(sigma[1][5].item<float>(), joint5[1].std(false).item<float>(), 1e-4);
  // The paper's inference input: ones give mu = 1, sigma = 0.
  auto [mu1, sigma1] = packer.stats(torch::ones({1, 97}), false);
  EXPECT_NEAR(mu1.min().item<float>(), 1, 1e-6);
  EXPECT_NEAR(sigma1.max().item<float>(), 0, 1e-5);
  // Root mean square per joint (the speed of the speed loss): sqrt(mu^2 + sigma^2).
  auto rms = packer.rms(x);
  EXPECT_NEAR(rms[1][5].item<float>(), joint5[1].pow(2).mean().sqrt().item<float>(), 1e-4);
}

void expect_shapes(const ModelConfig& c, const PoseShape& s, const std::vector<int>& enc_lengths,
                   const std::vector<int>& dec_lengths) {
  MotionVae vae(c, s);
  const int B = 5;
  auto x = torch::randn({B, s.dim});
  // Encoder block by block.
  auto h = vae->packer.pack(x);
  if (c.previous_pose) h = torch::cat({h, vae->packer.pack(x)}, 1);
  for (int i = 0; i < 5; ++i) {
    h = vae->encoder->down[i](h);
    ASSERT_EQ(h.sizes(), (std::vector<int64_t>{B, c.encoder_channels[i], enc_lengths[i]})) << "down " << i;
    h = vae->encoder->features[i](h);
    ASSERT_EQ(h.sizes(), (std::vector<int64_t>{B, c.encoder_channels[i], enc_lengths[i]})) << "features " << i;
  }
  EXPECT_EQ(vae->encoder->lengths, enc_lengths);
  EXPECT_EQ(vae->decoder->lengths, dec_lengths);
  // Decoder block by block.
  auto [smu, ssigma] = vae->packer.stats(x, c.style_stats == StyleStats::kPose);
  auto d = torch::randn({B, c.decoder_channels[0], c.decoder_length});
  for (int i = 0; i < 7; ++i) {
    d = vae->decoder->adaptive[i](d, smu, ssigma);
    ASSERT_EQ(d.sizes(), (std::vector<int64_t>{B, c.decoder_channels[i], dec_lengths[i]})) << "adaptive " << i;
    if (i < 6) {
      d = vae->decoder->up[i](d);
      ASSERT_EQ(d.sizes(), (std::vector<int64_t>{B, c.decoder_channels[i + 1], dec_lengths[i + 1]})) << "up " << i;
    }
  }
  auto out = vae->forward(x, x, x, torch::zeros({B, c.latent}));
  EXPECT_EQ(out.next.sizes(), (std::vector<int64_t>{B, s.dim}));
  EXPECT_EQ(out.mu.sizes(), (std::vector<int64_t>{B, c.latent}));
  EXPECT_EQ(out.logvar.sizes(), (std::vector<int64_t>{B, c.latent}));
  if (c.recurrent()) {
    EXPECT_EQ(out.hidden.sizes(), (std::vector<int64_t>{B, vae->state_size()}));
  } else {
    EXPECT_FALSE(out.hidden.defined());
  }
  // Constant channels are not modelled: the output keeps them at zero.
  for (int dd = 0; dd < s.dim; ++dd)
    if (!s.modelled[dd]) {
      EXPECT_EQ(out.next.select(1, dd).abs().max().item<float>(), 0);
    }
  Discriminator disc(c, s.dim);
  auto p = disc(out.next);
  EXPECT_EQ(p.sizes(), (std::vector<int64_t>{B, 1}));
  EXPECT_TRUE((p > 0).all().item<bool>() && (p < 1).all().item<bool>());
}

TEST(MotionVae, DefaultConfigShapes) {
  expect_shapes(ModelConfig{}, mb_shape(), {17, 9, 5, 3, 2}, {3, 3, 3, 5, 9, 17, 33});
}

TEST(MotionVae, SixDLayoutShapes) {
  // W = 6 channels; the root's 7 features take 2 positions, so P = 32 (encoder 32 -> 16 -> ... ->
  // 1; the decoder's 33 is cropped to 32).
  const PoseShape s = mb_6d_shape();
  EXPECT_EQ(s.width, 6);
  EXPECT_EQ(s.positions, 32);
  expect_shapes(ModelConfig{}, s, {16, 8, 4, 2, 1}, {3, 3, 3, 5, 9, 17, 33});
}

TEST(MotionVae, NonDefaultConfigShapes) {
  ModelConfig c;
  c.latent = 7;
  c.encoder_channels = {4, 6, 8, 10, 12};
  c.decoder_channels = {12, 10, 8, 8, 6, 6, 5};
  c.decoder_length = 2;
  c.previous_pose = false;
  c.residual = false;
  c.style_stats = StyleStats::kPose;
  // daz: 7 + 42 * 3 features -> 45 positions; 2 -> 3 -> 5 -> 9 -> 17 -> 33 -> 65, cropped to 45.
  expect_shapes(c, daz_shape(), {23, 12, 6, 3, 2}, {2, 3, 5, 9, 17, 33, 65});
}

TEST(MotionVae, RecurrentVariantShapes) {
  for (Variant v : {Variant::kGru, Variant::kLstm, Variant::kNone}) {
    ModelConfig c;
    c.variant = v;
    c.recurrent_hidden = 16;
    expect_shapes(c, mb_shape(), {17, 9, 5, 3, 2}, {3, 3, 3, 5, 9, 17, 33});
  }
}

// Section 3.4: a probability that the pose x_t+1 is real, from that pose alone.
// The multiply-adds of one step, layer by layer from the architecture (every weight once per
// output position; a transposed convolution's once per input position, each input feeding 3
// outputs; norms and style projections once), on the shipped daz shape: 2,167,280.
TEST(MotionVae, MacsPerFrameCountEachLayerAtItsPositions) {
  const ModelConfig c;
  const PoseShape s = daz_6d_shape();
  ASSERT_EQ(s.positions, 44);
  ASSERT_EQ(s.joints, 43);
  double want = 0;
  int channels = 2 * s.width, length = s.positions;  // x_t and x_t - x_t-1
  for (int out : c.encoder_channels) {
    length = (length - 1) / 2 + 1;
    want += 3.0 * channels * out * length + out + 3.0 * out * out * length;  // down, norm, 3 features
    channels = out;
  }
  want += 2.0 * c.latent * channels * length;  // mu, logvar
  const std::vector<int> lengths = {3, 3, 5, 9, 17, 33, 65};  // up0 has stride 1, the rest 2
  const auto& d = c.decoder_channels;
  want += static_cast<double>(d[0]) * c.decoder_length * c.latent;  // project
  for (int i = 0; i < 7; ++i) {
    want += 2.0 * d[i] * s.joints + 3.0 * d[i] * d[i] * lengths[i];  // to_mu, to_sigma, conv
    if (i < 6) want += 3.0 * d[i] * d[i + 1] * lengths[i];  // up: at its input's positions either way
  }
  want += static_cast<double>(s.width) * d[6] * s.positions;  // head
  EXPECT_EQ(want, 2167280);
  EXPECT_EQ(MotionVae(c, s)->macs_per_frame(), want);
}

TEST(Discriminator, JudgesThePoseAsAProbability) {
  const PoseShape s = mb_shape();
  Discriminator d(ModelConfig{}, s.dim);
  torch::NoGradGuard no_grad;
  EXPECT_EQ(d->mlp->ptr<torch::nn::LinearImpl>(0)->weight.size(1), s.dim);
  const auto p = d(30 * torch::randn({4, s.dim}));
  EXPECT_EQ(p.sizes(), (std::vector<int64_t>{4, 1}));
  EXPECT_GE(p.min().item<float>(), 0);
  EXPECT_LE(p.max().item<float>(), 1);
}

TEST(AdaptiveBlock, MatchesHandComputedEquation7) {
  AdaptiveBlock block(2, 2, true);
  torch::NoGradGuard no_grad;
  // gamma, beta; A_mu, b_mu; A_sigma, b_sigma chosen by hand.
  block->gamma.copy_(torch::tensor({2.0f, 0.5f}));
  block->beta.copy_(torch::tensor({0.0f, 1.0f}));
  block->to_mu->weight.copy_(torch::tensor({{1.0f, 0.0f}, {0.0f, 2.0f}}));
  block->to_mu->bias.copy_(torch::tensor({0.5f, -1.0f}));
  block->to_sigma->weight.copy_(torch::tensor({{3.0f, 0.0f}, {1.0f, 1.0f}}));
  block->to_sigma->bias.copy_(torch::tensor({0.0f, 0.25f}));
  auto z = torch::tensor({{{1.0f, 2.0f, 3.0f}, {4.0f, 4.0f, 10.0f}}});  // (1, 2, 3)
  auto mu_s = torch::tensor({{0.2f, 0.4f}});
  auto sigma_s = torch::tensor({{0.1f, 0.3f}});
  auto out = block->adain(z, mu_s, sigma_s);
  // Channel 0: mean 2, population std sqrt(2/3); mu_hat = 0.2 + 0.5 = 0.7; sigma_hat = 0.3.
  // Channel 1: mean 6, std sqrt(8); mu_hat = 0.8 - 1 = -0.2; sigma_hat = 0.1 + 0.3 + 0.25 = 0.65.
  const double eps = AdaptiveBlockImpl::kEps;
  const double s0 = std::sqrt(2.0 / 3.0), s1 = std::sqrt(8.0);
  const double z0[3] = {1, 2, 3}, z1[3] = {4, 4, 10};
  for (int l = 0; l < 3; ++l) {
    const double e0 = 0.3 * ((z0[l] - 2) / (s0 + eps) * 2.0 + 0.0) + 0.7;
    const double e1 = 0.65 * ((z1[l] - 6) / (s1 + eps) * 0.5 + 1.0) - 0.2;
    EXPECT_NEAR(out[0][0][l].item<double>(), e0, 1e-5) << l;
    EXPECT_NEAR(out[0][1][l].item<double>(), e1, 1e-5) << l;
  }
}

TEST(AdaptiveBlock, UnstyledSkipsScaleAndShift) {
  AdaptiveBlock block(1, 2, false);
  auto z = torch::tensor({{{1.0f, 3.0f}}});
  auto out = block->adain(z, torch::Tensor(), torch::Tensor());
  EXPECT_NEAR(out[0][0][0].item<float>(), -1, 1e-4);  // gamma 1, beta 0: plain instance norm
  EXPECT_NEAR(out[0][0][1].item<float>(), 1, 1e-4);
}

TEST(MotionVae, StyleInputChangesOnlyAdainOutput) {
  ModelConfig c;
  const PoseShape s = mb_shape();
  torch::NoGradGuard no_grad;
  auto x = torch::randn({3, s.dim}), other = torch::randn({3, s.dim}), eps = torch::zeros({3, c.latent});
  MotionVae adain(c, s);
  EXPECT_FALSE(torch::allclose(adain->forward(x, x, x, eps).next, adain->forward(x, x, other, eps).next));
  c.variant = Variant::kNone;
  MotionVae none(c, s);
  EXPECT_TRUE(torch::equal(none->forward(x, x, x, eps).next, none->forward(x, x, other, eps).next));
}

// posterior "transition": training draws z from a second encoder that reads x_t+1 too; without
// x_t+1 (inference) z comes from the current-state encoder, the learned prior, as with "pose".
TEST(MotionVae, TransitionPosteriorReadsTheNextPoseOnlyWhenGiven) {
  ModelConfig c;
  const PoseShape s = mb_shape();
  torch::NoGradGuard no_grad;
  auto x = torch::randn({3, s.dim}), next = torch::randn({3, s.dim}), eps = torch::randn({3, c.latent});
  MotionVae pose(c, s);
  EXPECT_FALSE(pose->posterior);
  c.posterior = Posterior::kTransition;
  MotionVae transition(c, s);
  ASSERT_TRUE(transition->posterior);
  auto to = transition->named_parameters();
  for (const auto& p : pose->named_parameters()) to[p.key()].copy_(p.value());
  // The inference path is the same network.
  const auto prior = transition->forward(x, x, x, eps);
  EXPECT_TRUE(torch::allclose(prior.next, pose->forward(x, x, x, eps).next));
  EXPECT_FALSE(prior.q_mu.defined());
  // Given x_t+1, z is the posterior's, and it depends on x_t+1.
  const auto a = transition->forward(x, x, x, eps, {}, next), b = transition->forward(x, x, x, eps, {}, x);
  EXPECT_EQ(a.q_mu.sizes(), prior.mu.sizes());
  EXPECT_TRUE(torch::allclose(a.mu, prior.mu));  // the prior is still returned for the KL
  EXPECT_FALSE(torch::allclose(a.next, b.next));
  EXPECT_FALSE(torch::allclose(a.q_mu, b.q_mu));
  // Not counted in a generator step's work.
  EXPECT_EQ(transition->macs_per_frame(), pose->macs_per_frame());
}

// decoder_state: the decoder reads the state beside z. With z and the style held fixed, the
// paper's decoder ignores a change of x_t - x_t-1 that reaches it only through the encoder;
// this one does not, and its projection and head grow by the packed state.
TEST(MotionVae, DecoderStateReadsTheStateBesideZ) {
  ModelConfig c;
  c.style_stats = StyleStats::kPose;
  const PoseShape s = mb_shape();
  torch::NoGradGuard no_grad;
  const int in_channels = 2 * s.width;
  auto z = torch::randn({3, c.latent}), state = torch::randn({3, in_channels, s.positions});
  auto mu = torch::randn({3, 1}), sigma = torch::rand({3, 1}) + 0.5;
  Decoder plain(c, c.latent, s.width, s.positions, 1);
  Decoder reading(c, c.latent, s.width, s.positions, 1, in_channels);
  EXPECT_EQ(reading->project->weight.size(1), c.latent + in_channels * s.positions);
  EXPECT_EQ(reading->head->weight.size(1), c.decoder_channels[6] + in_channels);
  const auto a = reading->forward(z, mu, sigma, state), b = reading->forward(z, mu, sigma, state + 1);
  EXPECT_EQ(a.sizes(), plain->forward(z, mu, sigma).sizes());
  EXPECT_FALSE(torch::allclose(a, b));
  // In the whole network: more multiply-adds, the same output shape.
  MotionVae paper(c, s);
  c.decoder_state = true;
  MotionVae with_state(c, s);
  auto x = torch::randn({3, s.dim}), eps = torch::randn({3, c.latent});
  EXPECT_EQ(with_state->forward(x, x, x, eps).next.sizes(), paper->forward(x, x, x, eps).next.sizes());
  EXPECT_GT(with_state->macs_per_frame(), paper->macs_per_frame());
}

// A span of root features read as "output" (`set` switches it on): not read from x_t, x_t-1 or
// the style, and predicted absolutely. With the same weights the model equals "state" fed poses
// whose span is zero; the body is still read.
void expect_span_not_read(void (*set)(ModelConfig&), int begin, int size) {
  ModelConfig c;
  const PoseShape s = mb_shape();
  torch::NoGradGuard no_grad;
  auto x = torch::randn({3, s.dim}), eps = torch::randn({3, c.latent});
  auto no_span = x.clone(), body_moved = x.clone();
  no_span.narrow(1, begin, size).zero_();
  body_moved.narrow(1, 10, 3).add_(1);
  MotionVae state(c, s);
  set(c);
  MotionVae output(c, s);
  auto to = output->named_parameters();
  for (const auto& p : state->named_parameters()) to[p.key()].copy_(p.value());
  EXPECT_FALSE(torch::allclose(state->forward(x, x, x, eps).next, state->forward(no_span, no_span, no_span, eps).next));
  const auto next = output->forward(x, x, x, eps).next;
  EXPECT_TRUE(torch::allclose(next, state->forward(no_span, no_span, no_span, eps).next));
  EXPECT_FALSE(torch::allclose(next, output->forward(body_moved, body_moved, body_moved, eps).next));
}

// root_path "output": the root's heading change and displacement (features 4-6).
TEST(MotionVae, OutputRootPathIsNotRead) {
  expect_span_not_read([](ModelConfig& c) { c.root_path = RootMode::kOutput; }, FeatureLayout::kPathBegin,
                       FeatureLayout::kPathSize);
}

// root_height "output": the root's height (feature 0).
TEST(MotionVae, OutputRootHeightIsNotRead) {
  expect_span_not_read([](ModelConfig& c) { c.root_height = RootMode::kOutput; }, FeatureLayout::kHeight, 1);
}

TEST(ModelConfig, RejectsBadValuesByName) {
  // A choice spelt wrong is refused with the allowed ones, naming the key.
  for (const auto& [key, bad] : {std::pair{"variant", "transformer"}, {"root_path", "input"}, {"root_height", "input"},
                                 {"style_stats", "frame"}, {"posterior", "future"}}) {
    nlohmann::json j = ModelConfig{};
    j[key] = bad;
    try {
      j.get<ModelConfig>();
      ADD_FAILURE() << key << " '" << bad << "' was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(key) + " '" + bad + "' is not one of"), std::string::npos)
          << e.what();
    }
  }
  ModelConfig c;
  c.decoder_channels = {8, 8};
  EXPECT_THROW(c.validate(), std::exception);
  c = ModelConfig{};
  c.decoder_length = 1;
  EXPECT_THROW(c.validate(), std::exception);
}

}  // namespace
}  // namespace motion
