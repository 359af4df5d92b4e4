// The latent noise (train.noise_halflife, docs/MODEL.md "Lever 10"): each frame's draw N(0, 1),
// consecutive draws correlated as the halflife says, a new session stationary from its first
// frame, and both engines drawing it.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "model/generate/generator.h"
#include "model/generate/latent_noise.h"
#include "model/runtime/native_generator.h"
#include "native_fixtures.h"

namespace motion {
namespace {

constexpr int kSize = 8;

// The draws of one process over `frames` frames, frame-major; its correlation halves over
// `halflife` frames.
std::vector<float> draws(double halflife, int frames, float scale = 1) {
  std::mt19937_64 rng(7);
  std::vector<float> state, out(static_cast<size_t>(frames) * kSize);
  const double rho = noise_correlation(halflife, 1);
  for (int t = 0; t < frames; ++t) draw_latent_noise(rng, rho, scale, state, out.data() + t * kSize, kSize);
  return out;
}

double mean_square(const std::vector<float>& x) {
  double s = 0;
  for (float v : x) s += double(v) * v;
  return s / x.size();
}

// The correlation of each dimension with itself `lag` frames later, pooled over dimensions.
double autocorrelation(const std::vector<float>& x, int lag) {
  double cross = 0, square = 0;
  const size_t frames = x.size() / kSize;
  for (size_t t = 0; t + lag < frames; ++t)
    for (int i = 0; i < kSize; ++i) {
      cross += double(x[t * kSize + i]) * x[(t + lag) * kSize + i];
      square += double(x[t * kSize + i]) * x[t * kSize + i];
    }
  return cross / square;
}

TEST(LatentNoise, EachDrawIsStandardNormalAndItsCorrelationHalvesOverTheHalflife) {
  const auto x = draws(8, 40000);
  EXPECT_NEAR(mean_square(x), 1.0, 0.05);
  EXPECT_NEAR(autocorrelation(x, 1), std::exp2(-1.0 / 8), 0.01);
  EXPECT_NEAR(noise_correlation(0.25, 32), std::exp2(-1.0 / 8), 1e-12);  // seconds at an fps
  EXPECT_NEAR(autocorrelation(x, 8), 0.5, 0.04);
  EXPECT_NEAR(autocorrelation(x, 32), 0.0625, 0.04);
}

TEST(LatentNoise, ANewSessionStartsStationary) {
  // The first draw of 4,000 fresh sessions: N(0, 1), not the 1 - rho^2 of a process started at 0.
  std::vector<float> first;
  for (uint64_t seed = 0; seed < 4000; ++seed) {
    std::mt19937_64 rng(seed);
    std::vector<float> state, out(kSize);
    draw_latent_noise(rng, noise_correlation(8, 1), 1, state, out.data(), kSize);
    ASSERT_EQ(state.size(), static_cast<size_t>(kSize));
    first.insert(first.end(), out.begin(), out.end());
  }
  EXPECT_NEAR(mean_square(first), 1.0, 0.04);
}

TEST(LatentNoise, HalflifeZeroDrawsEachFrameAfreshAndKeepsNoState) {
  const auto x = draws(0, 20000, 2);
  EXPECT_NEAR(mean_square(x), 4.0, 0.15);
  EXPECT_NEAR(autocorrelation(x, 1), 0.0, 0.02);
  std::mt19937_64 rng(1);
  std::vector<float> state, out(kSize);
  draw_latent_noise(rng, noise_correlation(0, 30), 1, state, out.data(), kSize);
  EXPECT_TRUE(state.empty());
}

// A copy of `model` whose manifest sets train.noise_halflife (seconds).
std::string with_halflife(const std::string& model, double halflife) {
  const auto dir = test::temp_path("latent_noise_halflife");
  std::filesystem::remove_all(dir);
  std::filesystem::copy(model, dir, std::filesystem::copy_options::recursive);
  nlohmann::json m;
  std::ifstream(dir / "manifest.json") >> m;
  m["config"]["train"]["noise_halflife"] = halflife;
  std::ofstream(dir / "manifest.json") << m.dump();
  return dir.string();
}

std::vector<std::vector<float>> roll_out(const Generator& g, int frames) {
  std::vector<SessionState> states;
  for (uint64_t rng = 100; rng < 103; ++rng)
    states.push_back(g.start(Seed{}, rng, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures));
  std::vector<std::vector<float>> out;
  for (int t = 0; t < frames; ++t) testing::step_all(g, states, out);
  return out;
}

TEST(LatentNoise, BothEnginesDrawItFromTheManifest) {
  const std::string plain = testing::tiny_model("adain", "transition");
  const std::string correlated = with_halflife(plain, 0.25);
  const auto native = roll_out(*load_native_generator(correlated), 20);
  const auto torch = roll_out(*load_generator(correlated, 1), 20);
  const auto independent = roll_out(*load_native_generator(plain), 20);
  for (size_t i = 0; i < native.size(); ++i) {
    EXPECT_LE(testing::distance(native[i], torch[i]), 1e-4) << "session " << i;
    EXPECT_GT(testing::distance(native[i], independent[i]), 1e-3) << "session " << i;
  }
}

}  // namespace
}  // namespace motion
