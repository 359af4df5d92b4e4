#include <gtest/gtest.h>

#include <set>

#include "model/data/dataset.h"
#include "model/data/error.h"
#include "test_util.h"

namespace motion {
namespace {

DatasetConfig config() {
  DatasetConfig c;
  c.data_root = test::kCmu;
  return c;
}

TEST(Dataset, IndexHasEveryRow) {
  const auto rows = read_index(test::kCmu + "/index.tsv");
  EXPECT_EQ(rows.size(), 173u);
  EXPECT_EQ(rows[0].trial, "07_01");
  EXPECT_EQ(rows[0].skeleton, "asfamc/07/07.asf");
  EXPECT_EQ(rows[0].frames, 316);
}

TEST(Dataset, ReadTrialDropsTheRestFrameAndLeadingZeroFrames) {
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv")) {
    if (r.release != "mb" || (r.trial != "09_10" && r.trial != "07_12" && r.trial != "07_05")) continue;
    const Motion raw = read_trial(test::kCmu, r, false), m = read_trial(test::kCmu, r);
    const int zeros = r.trial == "09_10" ? 4 : r.trial == "07_12" ? 1 : 0;
    EXPECT_EQ(m.frames, raw.frames - 1 - zeros) << r.trial;
    EXPECT_EQ(m.frame(0)[0], raw.frame(1 + zeros)[0]) << r.trial;
    EXPECT_NE(m.frame(0)[1], 0.0) << r.trial;  // the root is off the floor, not at the origin
  }
}

TEST(Dataset, DefaultIsMbWalkRunSplitByTrialStratified) {
  const Dataset ds = Dataset::load(config());
  EXPECT_EQ(ds.rows.size(), 43u);
  EXPECT_EQ(ds.train_trials.size() + ds.test_trials.size(), 43u);
  std::set<std::string> train(ds.train_trials.begin(), ds.train_trials.end());
  for (const auto& t : ds.test_trials) EXPECT_FALSE(train.count(t)) << t;
  // Stratified: both labels in both splits, about 20% of each label in test.
  std::map<std::string, int> test_labels;
  for (const IndexRow& r : ds.rows)
    if (std::find(ds.test_trials.begin(), ds.test_trials.end(), r.trial) != ds.test_trials.end()) ++test_labels[r.label];
  EXPECT_EQ(test_labels["walk"], 6);  // round(0.2 * 31)
  EXPECT_EQ(test_labels["run"], 2);   // round(0.2 * 12)
  // Four 30 fps phase clips per trial, 97 features, rest frame dropped.
  EXPECT_EQ(ds.train.size(), 4 * ds.train_trials.size());
  EXPECT_EQ(ds.layout.dim(), 97);
  int frames120 = 0, frames30 = 0;
  for (const IndexRow& r : ds.rows) frames120 += r.frames - 1;  // (5 zero frames dropped too)
  for (const auto* split : {&ds.train, &ds.test})
    for (const FeatureClip& c : *split) frames30 += c.frames;
  EXPECT_NEAR(frames30, frames120, 4 * 43);
  EXPECT_EQ(ds.normalizer.mean.size(), 97u);
}

TEST(Dataset, SplitIsDeterministicFromTheSeed) {
  DatasetConfig c = config();
  c.labels = {"run"};
  const Dataset a = Dataset::load(c), b = Dataset::load(c);
  EXPECT_EQ(a.test_trials, b.test_trials);
  std::set<std::vector<std::string>> splits;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    c.split_seed = seed;
    splits.insert(Dataset::load(c).test_trials);
  }
  EXPECT_GT(splits.size(), 1u);
}

TEST(Dataset, PairsAndWindows) {
  DatasetConfig c = config();
  c.labels = {"run"};
  c.window = 30;
  const Dataset ds = Dataset::load(c);
  const auto p = ds.pairs(ds.train);
  size_t want = 0;
  for (const FeatureClip& clip : ds.train) want += clip.frames - 1;
  EXPECT_EQ(p.count(), want);
  EXPECT_EQ(p.cur.size(), want * 97);
  // next of pair k is cur of pair k+1 within a clip; prev of a clip's first pair is its cur.
  for (int d = 0; d < 97; ++d) {
    EXPECT_EQ(p.next[d], p.cur[97 + d]);
    EXPECT_EQ(p.prev[d], p.cur[d]);
    EXPECT_EQ(p.prev[97 + d], p.cur[d]);
  }
  // Normalised: mean ~0 over the train pairs for a modelled channel.
  double mean = 0;
  for (size_t k = 0; k < p.count(); ++k) mean += p.cur[k * 97 + FeatureLayout::kHeight];
  EXPECT_NEAR(mean / p.count(), 0, 0.1);
  const auto w = ds.windows(ds.test, 10);
  ASSERT_FALSE(w.empty());
  for (const FeatureClip& win : w) {
    EXPECT_EQ(win.frames, 30);
    EXPECT_EQ(win.values.size(), 30u * 97);
  }
  // A clip shorter than the window is padded with its last pose.
  FeatureClip shortc{"x", "run", 97, 3, std::vector<float>(3 * 97, 0.0f)};
  for (int d = 0; d < 97; ++d) shortc.values[2 * 97 + d] = 1;
  const auto pw = ds.windows({shortc}, 5);
  ASSERT_EQ(pw.size(), 1u);
  EXPECT_EQ(pw[0].frame(29)[5], 1);
}

TEST(Dataset, OtherLabelsAndMirroringLoad) {
  DatasetConfig c = config();
  c.labels = {"walk", "run", "climb", "dance", "basketball", "swordplay"};
  c.mirror = true;
  const Dataset ds = Dataset::load(c);
  EXPECT_EQ(ds.rows.size(), 43u + 13 + 19 + 14 + 3);
  int mirrored = 0;
  for (const FeatureClip& clip : ds.train) mirrored += clip.mirrored;
  EXPECT_EQ(mirrored * 2, static_cast<int>(ds.train.size()));
  for (const FeatureClip& clip : ds.test) EXPECT_FALSE(clip.mirrored);
}

TEST(Dataset, EveryReleaseLoadsWithAllLabels) {
  for (const char* release : {"daz", "asfamc", "other"}) {
    DatasetConfig c = config();
    c.release = release;
    c.labels = {};
    const Dataset ds = Dataset::load(c);
    EXPECT_FALSE(ds.train.empty()) << release;
    EXPECT_EQ(ds.layout.dim(), std::string(release) == "daz" ? 7 + 42 * 3 : 97) << release;
  }
}

TEST(Dataset, UnknownSelectionIsNotFound) {
  DatasetConfig c = config();
  c.labels = {"juggling"};
  EXPECT_THROW(Dataset::load(c), NotFound);
  c = config();
  c.data_root = "/nonexistent";
  EXPECT_THROW(Dataset::load(c), NotFound);
}

}  // namespace
}  // namespace motion
