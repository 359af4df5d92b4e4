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
  const auto raw = test::raw_index_rows();
  ASSERT_GT(raw.size(), 100u);
  ASSERT_EQ(rows.size(), raw.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].trial, raw[i][0]);
    EXPECT_EQ(rows[i].release, raw[i][1]);
    EXPECT_EQ(rows[i].label, raw[i][5]);
  }
  EXPECT_EQ(rows[0].trial, "07_01");
  EXPECT_EQ(rows[0].skeleton, "asfamc/07/07.asf");
  EXPECT_EQ(rows[0].frames, 316);
}

TEST(Dataset, ReadTrialDropsTheRestFrameAndLeadingZeroFrames) {
  int checked = 0;
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv")) {
    if (r.release != "mb" || (r.trial != "09_10" && r.trial != "07_12" && r.trial != "07_05")) continue;
    ++checked;
    const Motion raw = read_trial(test::kCmu, r, false), m = read_trial(test::kCmu, r);
    const int zeros = r.trial == "09_10" ? 4 : r.trial == "07_12" ? 1 : 0;
    EXPECT_EQ(m.frames, raw.frames - 1 - zeros) << r.trial;
    EXPECT_EQ(m.frame(0)[0], raw.frame(1 + zeros)[0]) << r.trial;
    EXPECT_NE(m.frame(0)[1], 0.0) << r.trial;  // the root is off the floor, not at the origin
  }
  EXPECT_EQ(checked, 3);
}

TEST(Dataset, DefaultIsMbWalkRunSplitByTrialStratified) {
  const Dataset ds = Dataset::load(config());
  const int walks = test::raw_index_count(5, "walk", "mb"), runs = test::raw_index_count(5, "run", "mb");
  ASSERT_GT(walks, 1);
  ASSERT_GT(runs, 1);
  EXPECT_EQ(ds.rows.size(), static_cast<size_t>(walks + runs));
  EXPECT_EQ(ds.train_trials.size() + ds.test_trials.size(), ds.rows.size());
  std::set<std::string> train(ds.train_trials.begin(), ds.train_trials.end());
  for (const auto& t : ds.test_trials) EXPECT_FALSE(train.count(t)) << t;
  // Stratified: both labels in both splits, about 20% of each label in test.
  std::map<std::string, int> test_labels;
  for (const IndexRow& r : ds.rows)
    if (std::find(ds.test_trials.begin(), ds.test_trials.end(), r.trial) != ds.test_trials.end()) ++test_labels[r.label];
  EXPECT_EQ(test_labels["walk"], std::lround(0.2 * walks));
  EXPECT_EQ(test_labels["run"], std::lround(0.2 * runs));
  // Four 30 fps phase clips per trial, 97 features, rest frame dropped.
  EXPECT_EQ(ds.train.size(), 4 * ds.train_trials.size());
  EXPECT_EQ(ds.layout.dim(), 97);
  int frames120 = 0, frames30 = 0;
  for (const IndexRow& r : ds.rows) frames120 += r.frames - 1;  // (5 zero frames dropped too)
  for (const auto* split : {&ds.train, &ds.test})
    for (const FeatureClip& c : *split) frames30 += c.frames;
  EXPECT_NEAR(frames30, frames120, 4 * static_cast<int>(ds.rows.size()));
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

// A validation split is carved from what train would hold: test stays the same trials, so adding
// one never moves a model's test trials into training; all three are disjoint and cover the rows.
TEST(Dataset, ValidationSplitLeavesTestUnchanged) {
  DatasetConfig c = config();
  const Dataset plain = Dataset::load(c);
  c.validation_fraction = 0.15;
  const Dataset ds = Dataset::load(c);
  EXPECT_EQ(ds.test_trials, plain.test_trials);
  EXPECT_TRUE(plain.validation_trials.empty());
  EXPECT_TRUE(plain.validation.empty());
  std::map<std::string, int> seen;
  for (const auto* split : {&ds.train_trials, &ds.validation_trials, &ds.test_trials})
    for (const auto& t : *split) ++seen[t];
  EXPECT_EQ(seen.size(), ds.rows.size());
  for (const auto& [trial, n] : seen) EXPECT_EQ(n, 1) << trial;
  std::map<std::string, int> validation_labels;
  for (const IndexRow& r : ds.rows)
    if (std::count(ds.validation_trials.begin(), ds.validation_trials.end(), r.trial)) ++validation_labels[r.label];
  const int walks = test::raw_index_count(5, "walk", "mb"), runs = test::raw_index_count(5, "run", "mb");
  EXPECT_EQ(validation_labels["walk"], std::max(1L, std::lround(0.15 * walks)));
  EXPECT_EQ(validation_labels["run"], std::max(1L, std::lround(0.15 * runs)));
  EXPECT_EQ(ds.validation.size(), 4 * ds.validation_trials.size());  // four phases, never mirrored
  c.validation_fraction = 0.85;
  EXPECT_THROW(Dataset::load(c), InvalidArgument);
}

// Held-out subjects: every trial of subject 07 in test, of 08 in validation, none in train.
TEST(Dataset, HeldOutSubjectsGoWholeToTheirSplit) {
  DatasetConfig c = config();
  c.test_subjects = {"07"};
  c.validation_subjects = {"08"};
  c.test_fraction = 0;
  const Dataset ds = Dataset::load(c);
  auto subjects = [](const std::vector<std::string>& trials) {
    std::set<std::string> s;
    for (const auto& t : trials) s.insert(t.substr(0, 2));
    return s;
  };
  EXPECT_EQ(subjects(ds.test_trials), std::set<std::string>{"07"});
  EXPECT_EQ(subjects(ds.validation_trials), std::set<std::string>{"08"});
  EXPECT_FALSE(subjects(ds.train_trials).count("07"));
  EXPECT_FALSE(subjects(ds.train_trials).count("08"));
  int sevens = 0;
  for (const auto& r : test::raw_index_rows()) sevens += r[1] == "mb" && r[0].rfind("07_", 0) == 0 && (r[5] == "walk" || r[5] == "run");
  EXPECT_EQ(static_cast<int>(ds.test_trials.size()), sevens);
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
  int want = 0;
  for (const auto& label : c.labels) want += test::raw_index_count(5, label, "mb");
  EXPECT_EQ(ds.rows.size(), static_cast<size_t>(want));
  EXPECT_GT(want, 43);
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
