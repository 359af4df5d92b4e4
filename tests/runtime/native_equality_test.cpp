// The native engine equals the torch one: each step on the same states and noise, per variant
// and for the shipped model, and 1,000-frame rollouts of the shipped model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/runtime/native_generator.h"
#include "native_fixtures.h"

namespace motion {
namespace {

// max |a - b| / max |b|: the difference relative to the size of the reference values.
double relative_difference(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double diff = 0, scale = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    diff = std::max(diff, std::abs(static_cast<double>(a[i]) - b[i]));
    scale = std::max(scale, std::abs(static_cast<double>(b[i])));
  }
  return scale > 0 ? diff / scale : diff;
}

std::vector<float> minus(const std::vector<float>& a, const std::vector<float>& b) {
  std::vector<float> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  return d;
}

struct StepComparison {
  double next = 0;      // worst relative difference of the next pose
  double change = 0;    // of the pose change (next - current): the network's own output
  double recurrent = 0;
  double output = 0;    // of the step's output in the session's format
};

// Steps `batch` sessions `steps` times; before each step the native sessions are copies of the
// torch ones (same poses, recurrent state and noise generator), so each step is compared alone.
StepComparison compare_steps(const std::string& model, int batch, int steps, OutputFormat format) {
  const auto torch = load_generator(model, 1);
  const auto native = load_native_generator(model);
  std::vector<SessionState> states;
  for (int i = 0; i < batch; ++i)
    states.push_back(torch->start(Seed{}, 100 + i, 1.0f,
                                  i % 2 ? StyleMode::kOnes : StyleMode::kCurrent, format));
  StepComparison worst;
  for (int step = 0; step < steps; ++step) {
    std::vector<SessionState> copies = states;
    std::vector<SessionState*> a, b;
    for (int i = 0; i < batch; ++i) a.push_back(&states[i]), b.push_back(&copies[i]);
    const std::vector<SessionState> before = states;
    std::vector<std::vector<float>> out_torch, out_native;
    torch->step(a, out_torch);
    native->step(b, out_native);
    for (int i = 0; i < batch; ++i) {
      worst.next = std::max(worst.next, relative_difference(copies[i].current, states[i].current));
      worst.change = std::max(worst.change, relative_difference(minus(copies[i].current, before[i].current),
                                                                minus(states[i].current, before[i].current)));
      worst.recurrent = std::max(worst.recurrent, relative_difference(copies[i].recurrent, states[i].recurrent));
      worst.output = std::max(worst.output, relative_difference(out_native[i], out_torch[i]));
      EXPECT_EQ(copies[i].frame, states[i].frame);
      EXPECT_NEAR(copies[i].heading, states[i].heading, 1e-5 * (1 + std::abs(states[i].heading)));
    }
  }
  return worst;
}

void expect_equal_steps(const std::string& model) {
  for (OutputFormat format : {OutputFormat::kFeatures, OutputFormat::kChannels, OutputFormat::kPositions}) {
    const StepComparison c = compare_steps(model, 5, 8, format);
    EXPECT_LE(c.next, 1e-5) << "format " << static_cast<int>(format);
    // The change alone is small (a 3-step tiny model barely moves), so the same absolute rounding
    // is a larger fraction of it: measured at most 2.2e-5 (tiny models), 1.8e-6 (shipped).
    EXPECT_LE(c.change, 1e-4) << "format " << static_cast<int>(format);
    EXPECT_LE(c.recurrent, 1e-5) << "format " << static_cast<int>(format);
    EXPECT_LE(c.output, 1e-5) << "format " << static_cast<int>(format);
    std::printf("format %d: next %.2g change %.2g recurrent %.2g output %.2g\n",
                static_cast<int>(format), c.next, c.change, c.recurrent, c.output);
  }
}

TEST(NativeEquality, AdainStepsEqualTorch) { expect_equal_steps(testing::tiny_model("adain")); }
TEST(NativeEquality, NoneStepsEqualTorch) { expect_equal_steps(testing::tiny_model("none")); }
TEST(NativeEquality, GruStepsEqualTorch) { expect_equal_steps(testing::tiny_model("gru")); }
TEST(NativeEquality, LstmStepsEqualTorch) { expect_equal_steps(testing::tiny_model("lstm")); }
// Trained with a posterior that reads x_t+1: its weights stay out of weights.native (the server's
// engine would refuse a tensor it does not use), and inference is the prior's on both engines.
TEST(NativeEquality, TransitionPosteriorStepsEqualTorch) { expect_equal_steps(testing::tiny_model("adain", "transition")); }
// The decoder reading the state beside z (projection) and beside its last block (head).
TEST(NativeEquality, DecoderStateStepsEqualTorch) { expect_equal_steps(testing::tiny_model("adain", "transition", true)); }
TEST(NativeEquality, DecoderStateGruStepsEqualTorch) { expect_equal_steps(testing::tiny_model("gru", "pose", true)); }
// The control read by the prior's heads and beside z (and beside a recurrent cell's state).
TEST(NativeEquality, ControlStepsEqualTorch) { expect_equal_steps(testing::tiny_model("adain", "transition", true, true)); }
TEST(NativeEquality, ControlGruStepsEqualTorch) { expect_equal_steps(testing::tiny_model("gru", "pose", true, true)); }
TEST(NativeEquality, ShippedModelStepsEqualTorch) { expect_equal_steps(testing::kShippedModel); }

// A batch larger than the native workspace runs in chunks with the same result.
TEST(NativeEquality, BatchLargerThanWorkspaceRunsInChunks) {
  const auto torch = load_generator(testing::kShippedModel, 1);
  const auto native = load_native_generator(testing::kShippedModel, true, 4);
  std::vector<SessionState> a, b;
  for (int i = 0; i < 10; ++i) {
    a.push_back(torch->start(Seed{}, i, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures));
    b.push_back(a.back());
  }
  std::vector<SessionState*> pa, pb;
  for (int i = 0; i < 10; ++i) pa.push_back(&a[i]), pb.push_back(&b[i]);
  std::vector<std::vector<float>> oa, ob;
  torch->step(pa, oa);
  native->step(pb, ob);
  ASSERT_EQ(ob.size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_LE(relative_difference(ob[i], oa[i]), 1e-5) << i;
  EXPECT_THROW(load_native_generator(testing::kShippedModel, true, 0), InvalidArgument);
  EXPECT_THROW(load_native_generator(testing::kShippedModel, true, 1 << 30), InvalidArgument);
}

// 1,000-frame rollouts of the shipped model from the same seeds, held to the per-step bound. With
// style "ones" they run free. With style "current" the pose feeds back through the style path and
// rounding differences can grow chaotically (an earlier shipped model, before 2026-12-23, measured
// over the kernel versions of docs/PERFORMANCE.md: 1.6-2.6e-6 by frame 100, 1.4-3.5e-5 by 300,
// 5e-3 to 7e-2 by 1,000), so the native sessions restart from the torch ones' states every 100
// frames: each window is held as tightly as the first, and a divergence that grows with the frame
// count still fails. Measured worst, relative to the features' largest value (today's model,
// AVX-512 kernels, 2026-12-25): current 4.6e-7 in the first window, 1.5e-6 in the later ones
// (2.1e-6 free-running to frame 1,000); ones 5.2e-7 by frame 100, 8.1e-7 by 1,000.
TEST(NativeEquality, ShippedModelThousandFrameRolloutsAgree) {
  constexpr int kWindow = 100;
  const auto torch = load_generator(testing::kShippedModel, 1);
  const auto native = load_native_generator(testing::kShippedModel);
  for (StyleMode style : {StyleMode::kCurrent, StyleMode::kOnes}) {
    const bool ones = style == StyleMode::kOnes;
    std::vector<SessionState> a, b;
    for (int i = 0; i < 3; ++i) {
      a.push_back(torch->start(Seed{}, 7 + i, 1.0f, style, OutputFormat::kFeatures));
      b.push_back(a.back());
    }
    std::vector<SessionState*> pa, pb;
    for (int i = 0; i < 3; ++i) pa.push_back(&a[i]), pb.push_back(&b[i]);
    std::vector<std::vector<float>> oa, ob;
    double first = 0, later = 0;  // worst over frames 1-100, and over 101-1000
    for (int frame = 1; frame <= 1000; ++frame) {
      if (!ones && frame % kWindow == 1)
        for (int i = 0; i < 3; ++i) b[i] = a[i];
      torch->step(pa, oa);
      native->step(pb, ob);
      for (int i = 0; i < 3; ++i) {
        ASSERT_EQ(b[i].frame, a[i].frame);
        double& worst = frame <= kWindow ? first : later;
        worst = std::max(worst, relative_difference(ob[i], oa[i]));
      }
    }
    std::printf("style %s: worst relative difference over frames 1-100 %.3g, 101-1000 %.3g (%s)\n",
                ones ? "ones" : "current", first, later, ones ? "free-running" : "windows of 100");
    EXPECT_LE(first, 1e-5);
    EXPECT_LE(later, 1e-5);
  }
}

}  // namespace
}  // namespace motion
