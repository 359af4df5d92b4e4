// The gait clock (model/data/gait_clock.h): every real walk and run has a stride phase at a human
// cadence, a mirrored clip runs half a stride apart, a body that does not step has none, and the
// dataset carries the clock as unit (sin, cos) features.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/gait_clock.h"
#include "test_util.h"

namespace motion {
namespace {

// Strides per second of a phase track at `fps`.
double stride_rate(const std::vector<double>& phase, double fps) {
  return (phase.back() - phase.front()) / (phase.size() - 1) * fps / (2 * M_PI);
}

TEST(GaitClock, EveryWalkAndRunTrialStridesAtAHumanCadence) {
  std::map<std::string, std::vector<double>> rates;
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv")) {
    if (r.label != "walk" && r.label != "run") continue;
    if (r.release != "mb" && r.release != "daz") continue;
    const Motion m = resample(read_trial(test::kCmu, r), 30);
    const std::vector<double> phase = stride_phase(m);
    ASSERT_EQ(phase.size(), static_cast<size_t>(m.frames)) << r.file;
    for (size_t f = 1; f < phase.size(); ++f) ASSERT_GT(phase[f], phase[f - 1]) << r.file << " frame " << f;
    rates[r.label].push_back(stride_rate(phase, 30));
  }
  ASSERT_EQ(rates["walk"].size() + rates["run"].size(),
            static_cast<size_t>(test::raw_index_count(5, "walk", "mb") + test::raw_index_count(5, "run", "mb") +
                                test::raw_index_count(5, "walk", "daz") + test::raw_index_count(5, "run", "daz")));
  // Adults walk at 0.7-1.2 strides per second and run at 1.2-1.8 (Dugan and Bhat 2005).
  double walk = 0, run = 0;
  for (double v : rates["walk"]) {
    EXPECT_GT(v, 0.6);
    EXPECT_LT(v, 1.3);
    walk += v / rates["walk"].size();
  }
  for (double v : rates["run"]) {
    EXPECT_GT(v, 1.0);
    EXPECT_LT(v, 2.0);
    run += v / rates["run"].size();
  }
  EXPECT_GT(run, walk + 0.2);
  std::printf("stride rate: walk %.2f /s (%zu trials), run %.2f /s (%zu)\n", walk, rates["walk"].size(), run,
              rates["run"].size());
}

TEST(GaitClock, AMirroredWalkIsHalfAStrideApart) {
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv")) {
    if (r.release != "daz" || r.trial != "07_05") continue;
    const Motion m = resample(read_trial(test::kCmu, r), 30);
    const std::vector<double> phase = stride_phase(m), mirrored = stride_phase(mirror(m));
    for (size_t f = 0; f < phase.size(); ++f)
      EXPECT_NEAR(std::remainder(mirrored[f] - phase[f] - M_PI, 2 * M_PI), 0, 0.05) << "frame " << f;
    return;
  }
  FAIL() << "daz 07_05 is not in the index";
}

TEST(GaitClock, ABodyThatDoesNotStepHasNoStridePhase) {
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv")) {
    if (r.release != "daz" || r.label != "walk") continue;
    Motion m = read_trial(test::kCmu, r);
    const size_t channels = m.skeleton.channel_count();
    for (int f = 1; f < m.frames; ++f) std::copy_n(m.frame(0), channels, m.values.data() + f * channels);
    try {
      stride_phase(m);
      FAIL() << "a standing body got a stride phase";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("pass each other 0 time"), std::string::npos) << e.what();
    }
    return;
  }
}

TEST(GaitClock, DatasetFeaturesEndWithTheClockAsUnitSinCos) {
  DatasetConfig c;
  c.data_root = test::kCmu;
  c.release = "daz";
  c.rotation = "6d";
  c.mirror = true;
  c.gait_clock = true;
  const Dataset ds = Dataset::load(c);
  const FeatureLayout& l = ds.layout;
  ASSERT_EQ(l.clock, l.dim() - FeatureLayout::kClockSize);
  EXPECT_EQ(l.names[l.clock], "gait.sin");
  EXPECT_EQ(l.names[l.clock + 1], "gait.cos");
  EXPECT_EQ(l.joint_of[l.clock], 0);  // the root's, so the network's positions stay as they were
  EXPECT_EQ(FeatureLayout::for_skeleton(l.skeleton, RotationFormat::k6d).dim(), l.clock);
  for (const auto* split : {&ds.train, &ds.test})
    for (const FeatureClip& clip : *split)
      for (int f = 0; f < clip.frames; ++f) {
        const float* x = clip.frame(f) + l.clock;
        ASSERT_NEAR(x[0] * x[0] + x[1] * x[1], 1.0, 1e-5) << clip.trial << " frame " << f;
      }
  EXPECT_FALSE(ds.normalizer.constant[l.clock]);
}

}  // namespace
}  // namespace motion
