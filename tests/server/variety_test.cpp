// Variety through the server (issue 47): sessions opened from one seed pose with different rng
// seeds, or with noise 0 and 1, stream different motion after 10 s (models/bandai; both asked
// for one motion style, so what differs is the noise's doing, not each session's style draw).
// "Different" is a nearest-window distance: each 1 s window of body poses against the other
// session's nearest within 1 s, so two phase-shifted copies of one loop read ~0.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

constexpr int kFps = 30, kFrames = 14 * kFps, kFrom = 10 * kFps;

// A models/bandai session from its first seed take of `label`, frame 10, in the "normal" style,
// unpaced, joint positions.
v1::OpenSession open_at(const std::string& label, uint64_t rng, float noise) {
  std::ifstream in(std::string(MOTION_SOURCE_DIR) + "/models/bandai/manifest.json");
  const auto manifest = nlohmann::json::parse(in);
  v1::OpenSession open;
  open.set_model_version("bandai");
  for (const auto& seed : manifest.at("seeds"))
    if (seed.at("label") == label) {
      open.mutable_seed()->mutable_dataset()->set_trial(seed.at("trial").get<std::string>());
      break;
    }
  open.mutable_seed()->mutable_dataset()->set_frame(10);
  open.set_rng_seed(rng);
  open.set_noise_scale(noise);
  open.set_max_frames(kFrames);
  open.set_format(v1::OUTPUT_FORMAT_POSITIONS);
  open.mutable_control()->set_motion_style("normal");
  return open;
}

// Each frame's joint positions relative to its first joint (the pelvis): the body, not its path.
std::vector<std::vector<double>> bodies(const StreamResult& r) {
  std::vector<std::vector<double>> out;
  for (const auto& f : r.frames) {
    std::vector<double> b(f.values().begin(), f.values().end());
    for (size_t i = 0; i < b.size(); ++i) b[i] -= f.values(i % 3);
    out.push_back(std::move(b));
  }
  return out;
}

// The median, over a's 1 s windows from 10 s on (6 frames 0.2 s apart, as the gate's, each frame's
// body relative to its own pelvis), of the RMS joint distance to b's nearest window starting
// within 1 s of it; metres (positions are in metres).
double nearest_window_distance(const StreamResult& a, const StreamResult& b) {
  constexpr int kSamples = 6, kStep = kFps / 5;
  const auto x = bodies(a), y = bodies(b);
  const auto window_distance = [&](int t, int u) {
    double d = 0;
    for (int k = 0; k < kSamples; ++k)
      for (size_t i = 0; i < x[t].size(); ++i) d += std::pow(x[t + k * kStep][i] - y[u + k * kStep][i], 2);
    return std::sqrt(d / (kSamples * x[t].size() / 3));
  };
  const int span = (kSamples - 1) * kStep;
  std::vector<double> nearest;
  for (int t = kFrom; t + span < static_cast<int>(x.size()); t += kStep) {
    double best = INFINITY;
    for (int u = std::max(0, t - kFps); u <= t + kFps && u + span < static_cast<int>(y.size()); ++u)
      best = std::min(best, window_distance(t, u));
    nearest.push_back(best);
  }
  std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2, nearest.end());
  return nearest.empty() ? 0 : nearest[nearest.size() / 2];
}

StreamResult stream(TestServer& t, const v1::OpenSession& open) {
  StreamResult r = run_stream(t.channel(), open);
  EXPECT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(r.frames.size(), static_cast<size_t>(kFrames));
  return r;
}

TEST(Variety, SessionsFromOneSeedStreamTheirOwnMotionAfterTenSeconds) {
  TestServer t;
  std::filesystem::create_directory_symlink(std::string(MOTION_SOURCE_DIR) + "/models/bandai", t.root() / "bandai");
  for (const char* label : {"walk", "run"}) {
    const StreamResult a = stream(t, open_at(label, 100, 1)), b = stream(t, open_at(label, 101, 1)),
                       still = stream(t, open_at(label, 100, 0));
    // The measure reads a phase-shifted copy of a session as itself: what it sees is not a phase.
    StreamResult shifted = a;
    shifted.frames.erase(shifted.frames.begin(), shifted.frames.begin() + 10);
    const double rng = nearest_window_distance(a, b), noise = nearest_window_distance(a, still),
                 copy = nearest_window_distance(a, shifted);
    std::printf("%s: rng seeds 100 / 101 %.1f mm, noise 1 / 0 %.1f mm, shifted copy %.2f mm\n", label, 1e3 * rng,
                1e3 * noise, 1e3 * copy);
    EXPECT_GT(rng, 0.010) << label;  // the bars' 10 mm (models/bars.toml "variety")
    EXPECT_GT(noise, 0.010) << label;
    EXPECT_LT(copy, 1e-6) << label;
  }
}

}  // namespace
}  // namespace motion::test
