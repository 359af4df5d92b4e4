// The session code (model.session_latent): drawn per session, read by the network, moved as an
// Ornstein-Uhlenbeck process with the model's half-life, scaled by the noise, kept by a state copy.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/net/model_config.h"
#include "model/runtime/native_generator.h"
#include "native_fixtures.h"

namespace motion {
namespace {

constexpr int kCode = 4;

const std::string& session_model() {
  static const std::string dir = testing::tiny_model("adain", "transition", true, kCode);
  return dir;
}

using testing::distance;
using testing::step_all;

TEST(SessionCode, EachSessionDrawsItsOwnAndTheNetworkReadsIt) {
  const auto g = load_native_generator(session_model());
  SessionState a = g->start(Seed{}, 5, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  SessionState b = g->start(Seed{}, 6, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  ASSERT_EQ(a.session_code.size(), static_cast<size_t>(kCode));
  EXPECT_GT(distance(a.session_code, b.session_code), 0.1);
  // The same state but for its code (and so the same noise): another next pose.
  SessionState other = a;
  for (float& v : other.session_code) v += 1.0f;
  std::vector<SessionState> states = {a, other};
  std::vector<std::vector<float>> out;
  step_all(*g, states, out);
  EXPECT_GT(distance(out[0], out[1]), 1e-4);
  // A model without a code has none; a state whose code does not fit the model is refused.
  const auto plain = load_native_generator(testing::tiny_model("adain", "transition", true));
  EXPECT_TRUE(plain->start(Seed{}, 5, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures).session_code.empty());
  std::vector<SessionState> wrong = {a};
  wrong[0].session_code.pop_back();
  EXPECT_THROW(step_all(*g, wrong, out), InvalidArgument);
}

// At noise 0 the code is read as 0, like z's noise: sessions of one seed are identical whatever
// their rng (to the rounding of their batch columns); at noise 1 they are not.
TEST(SessionCode, NoiseZeroReadsNoCode) {
  const auto g = load_native_generator(session_model());
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = g->info().seed_trials.front();
  for (float noise : {0.0f, 1.0f}) {
    std::vector<SessionState> states = {g->start(seed, 1, noise, StyleMode::kCurrent, OutputFormat::kFeatures),
                                        g->start(seed, 2, noise, StyleMode::kCurrent, OutputFormat::kFeatures)};
    std::vector<std::vector<float>> out;
    for (int i = 0; i < 5; ++i) step_all(*g, states, out);
    if (noise == 0)
      EXPECT_LT(distance(out[0], out[1]), 1e-5);
    else
      EXPECT_GT(distance(out[0], out[1]), 1e-4);
  }
}

// Over many sessions the code stays N(0, 1) and its correlation after one half-life is 1/2.
TEST(SessionCode, DriftsWithTheModelsHalfLife) {
  const auto g = load_native_generator(session_model());
  const ModelInfo& info = g->info();
  const int sessions = 64, lag = static_cast<int>(std::lround(ModelConfig{}.session_halflife * info.fps));
  std::vector<SessionState> states;
  for (int i = 0; i < sessions; ++i)
    states.push_back(g->start(Seed{}, 100 + i, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures));
  std::vector<float> first, last;
  for (const SessionState& s : states) first.insert(first.end(), s.session_code.begin(), s.session_code.end());
  std::vector<std::vector<float>> out;
  for (int i = 0; i < lag; ++i) step_all(*g, states, out);
  for (const SessionState& s : states) last.insert(last.end(), s.session_code.begin(), s.session_code.end());
  double xy = 0, yy = 0;
  for (size_t i = 0; i < first.size(); ++i) xy += first[i] * last[i], yy += last[i] * last[i];
  const double n = static_cast<double>(first.size());  // 256: a standard error of about 0.06
  EXPECT_NEAR(xy / n, 0.5, 0.2);
  EXPECT_NEAR(yy / n, 1.0, 0.3);
}

}  // namespace
}  // namespace motion
