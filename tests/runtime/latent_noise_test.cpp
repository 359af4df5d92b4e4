// model.noise_halflife: the latent noise a session draws is an AR(1) process of unit variance
// whose correlation halves in the halflife, the same on both engines; 0 keeps it white.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "model/generate/generator.h"
#include "model/runtime/native_generator.h"
#include "native_fixtures.h"
#include "tests/temp_path.h"

namespace motion {
namespace {

namespace fs = std::filesystem;

// A copy of a tiny checkpoint whose manifest asks for `halflife` seconds.
std::string with_halflife(double halflife) {
  const fs::path dir = test::temp_path("latent_noise_" + std::to_string(halflife));
  fs::remove_all(dir);
  fs::copy(testing::tiny_model("adain"), dir);
  nlohmann::json m = nlohmann::json::parse(std::ifstream(dir / "manifest.json"));
  m["config"]["model"]["noise_halflife"] = halflife;
  std::ofstream(dir / "manifest.json") << m.dump();
  return dir.string();
}

TEST(LatentNoise, HalflifeMakesTheNoiseAnAr1ProcessOfUnitVariance) {
  const double halflife = 0.5;
  const auto native = load_native_generator(with_halflife(halflife));
  const auto torch = load_generator(with_halflife(halflife), 1);
  const double fps = 30, a = std::pow(0.5, 1 / (halflife * fps));
  SessionState s = native->start(Seed{}, 5, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  SessionState t = s;
  std::vector<SessionState*> ps{&s}, pt{&t};
  std::vector<std::vector<float>> out;
  std::vector<float> last;
  double lag = 0, square = 0;
  int pairs = 0;
  for (int frame = 0; frame < 3000; ++frame) {
    native->step(ps, out);
    torch->step(pt, out);
    ASSERT_FALSE(s.noise.empty());  // one value per latent dimension
    EXPECT_EQ(s.noise, t.noise);  // one draw, whichever engine steps
    if (!last.empty())
      for (size_t i = 0; i < last.size(); ++i, ++pairs) {
        lag += last[i] * s.noise[i];
        square += s.noise[i] * s.noise[i];
      }
    last = s.noise;
  }
  EXPECT_NEAR(square / pairs, 1.0, 0.1);        // unit variance
  EXPECT_NEAR(lag / square, a, 0.01) << a;      // the halflife's correlation from frame to frame
}

// 0 (every manifest before the knob) draws a fresh eps per frame and keeps no noise state; a
// halflife changes the motion from the same rng.
TEST(LatentNoise, ZeroHalflifeKeepsTheNoiseWhite) {
  const auto white = load_native_generator(with_halflife(0));
  const auto slow = load_native_generator(with_halflife(2));
  SessionState a = white->start(Seed{}, 5, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  SessionState b = a;
  std::vector<SessionState*> pa{&a}, pb{&b};
  std::vector<std::vector<float>> oa, ob;
  for (int frame = 0; frame < 30; ++frame) {
    white->step(pa, oa);
    slow->step(pb, ob);
  }
  EXPECT_TRUE(a.noise.empty());
  EXPECT_FALSE(b.noise.empty());
  EXPECT_NE(oa, ob);
}

}  // namespace
}  // namespace motion
