// The bandai release on its real takes: every take folded with FK kept, hips and feet where a body
// has them, the fold keyed on the release, styles and subjects from the index, the dataset and its
// split, mirroring refused, bad files as clear errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"
#include "model/data/text_scan.h"
#include "test_util.h"

namespace motion {
namespace {

std::vector<IndexRow> bandai_rows() { return read_index(test::kBandai + "/index.tsv"); }

// The first take (in index order) with `label`.
IndexRow first_take(const std::string& label) {
  for (const IndexRow& r : bandai_rows())
    if (r.label == label) return r;
  ADD_FAILURE() << "no bandai take labelled " << label;
  return {};
}

TEST(Bandai, EveryTakeFoldsKeepingItsForwardKinematics) {
  const auto rows = bandai_rows();
  ASSERT_EQ(rows.size(), test::raw_index_rows(test::kBandai).size());
  double worst = 0, moved = 0, filed = 0;  // FK difference m; translation off the offset, OFFSET off it: cm
  int moving_roots = 0;
  std::map<std::string, std::pair<double, double>> bone;  // name -> shortest, longest
  Skeleton first;
  for (const IndexRow& r : rows) {
    SCOPED_TRACE(r.file);
    ASSERT_EQ(r.release, "bandai");
    const Motion raw = read_bvh(test::kBandai + "/" + r.file), m = read_trial(test::kBandai, r);
    EXPECT_EQ(m.frames, r.frames);
    ASSERT_EQ(m.skeleton.joints.size() + 1, raw.skeleton.joints.size());
    if (first.joints.empty()) first = m.skeleton;
    EXPECT_TRUE(same_layout(first, m.skeleton));
    // joint 0 the moving root (position + rotation), the others rotations on fixed offsets.
    EXPECT_EQ(m.skeleton.joints[0].name, "Hips");
    EXPECT_EQ(m.skeleton.joints[0].channels.size(), 6u);
    for (size_t j = 1; j < m.skeleton.joints.size(); ++j) {
      const Joint& joint = m.skeleton.joints[j];
      ASSERT_EQ(joint.channels.size(), 3u) << joint.name;
      for (Channel c : joint.channels) EXPECT_TRUE(is_rotation(c)) << joint.name;
      const double length = std::hypot(joint.offset[0], joint.offset[1], joint.offset[2]);
      auto& range = bone.try_emplace(joint.name, length, length).first->second;
      range = {std::min(range.first, length), std::max(range.second, length)};
      const int r = raw.skeleton.find(joint.name), c = raw.skeleton.channel_offset(r);
      for (int a = 0; a < 3; ++a) filed = std::max(filed, std::abs(raw.skeleton.joints[r].offset[a] - joint.offset[a]));
      for (int f = 0; f < raw.frames; ++f)
        for (int a = 0; a < 3; ++a) moved = std::max(moved, std::abs(raw.frame(f)[c + a] - joint.offset[a]));
    }
    bool root_moves = false;
    for (int f = 0; f < raw.frames && !root_moves; ++f)
      root_moves = std::any_of(raw.frame(f), raw.frame(f) + 6, [](double v) { return v != 0; });
    moving_roots += root_moves;
    const double d = test::fk_distance_by_name(raw, m);
    EXPECT_LT(d, 1e-6);
    worst = std::max(worst, d);
  }
  double spread = 0;
  for (const auto& [name, range] : bone) spread = std::max(spread, range.second - range.first);
  EXPECT_LT(spread, 0.1);  // cm: one skeleton
  std::printf("bandai: %zu takes folded, worst FK difference %.3g m; %d takes move joint_Root (composed into Hips); "
              "non-root translations within %.3g cm of their offsets, file OFFSETs within %.3g cm; bone-length "
              "spread across takes at most %.3g cm\n", rows.size(), worst, moving_roots, moved, filed, spread);
}

TEST(Bandai, HipsStandAtHipHeightWithTheFeetOnTheGround) {
  const IndexRow row = first_take("walk");
  const Motion m = read_trial(test::kBandai, row), raw = read_bvh(test::kBandai + "/" + row.file);
  const std::vector<double> p = joint_positions(m);
  const size_t n = m.skeleton.joints.size();
  const int hips = m.skeleton.find("Hips"), toes[2] = {m.skeleton.find("Toes_L"), m.skeleton.find("Toes_R")};
  ASSERT_EQ(hips, 0);
  std::vector<double> hip_heights;
  double lowest_toe = INFINITY;
  for (int f = 0; f < m.frames; ++f) {
    hip_heights.push_back(p[(f * n + hips) * 3 + 1]);
    for (int t : toes) lowest_toe = std::min(lowest_toe, p[(f * n + t) * 3 + 1]);
  }
  std::nth_element(hip_heights.begin(), hip_heights.begin() + hip_heights.size() / 2, hip_heights.end());
  const double median_hips = hip_heights[hip_heights.size() / 2];
  EXPECT_NEAR(median_hips, 0.93, 0.05) << row.trial;
  EXPECT_NEAR(lowest_toe, 0.0, 0.05) << row.trial;
  // Adding the position channels to the OFFSET instead would put the hips near 1.86 m.
  const double added = (raw.skeleton.joints[1].offset[1] + raw.frame(0)[7]) * raw.skeleton.unit_metres;
  EXPECT_GT(added, 1.7);
  std::printf("bandai %s: hips median height %.3f m, lowest toe %.3f m (channels added to OFFSET: hips %.2f m)\n",
              row.trial.c_str(), median_hips, lowest_toe, added);
}

TEST(Bandai, OnlyTheReleaseFoldsAPlainBvhIsReadAsItIs) {
  const IndexRow row = first_take("run");
  const std::string path = test::kBandai + "/" + row.file;
  EXPECT_EQ(release_of_path(path), "bandai");
  EXPECT_TRUE(has_translation_channels("bandai"));
  for (const char* other : {"mb", "daz", "other", "asfamc"}) EXPECT_FALSE(has_translation_channels(other));
  const Motion plain = read_release_bvh(path, ""), folded = read_release_bvh(path, "bandai");
  EXPECT_EQ(plain.skeleton.joints[0].name, "joint_Root");
  for (const Joint& j : plain.skeleton.joints) EXPECT_EQ(j.channels.size(), 6u) << j.name;
  EXPECT_EQ(folded.skeleton.joints[0].name, "Hips");
  EXPECT_DOUBLE_EQ(release_unit_metres("bandai"), 0.01);
  EXPECT_FALSE(has_rest_frame("bandai"));
}

TEST(Bandai, IndexGivesEveryTakeItsStyleAndItsSetAsSubject) {
  std::map<std::string, int> styles;
  for (const IndexRow& r : bandai_rows()) {
    // The trial name is dataset-N_CONTENT_STYLE_NNN: its style part must be the description's.
    std::vector<std::string> parts;
    std::stringstream in(r.trial);
    for (std::string part; std::getline(in, part, '_');) parts.push_back(part);
    ASSERT_EQ(parts.size(), 4u) << r.trial;
    EXPECT_EQ(r.style, parts[2]) << r.trial << ": " << r.description;
    EXPECT_EQ(r.label, parts[1]) << r.trial;
    EXPECT_EQ(subject_of(r.trial), parts[0]);
    EXPECT_EQ(r.file.substr(0, 4), parts[0] == "dataset-1" ? "set1" : "set2") << r.trial;
    ++styles[r.style];
  }
  EXPECT_GT(styles["elderly"], 0);
  for (const IndexRow& r : read_index(test::kCmu + "/index.tsv")) EXPECT_EQ(r.style, "") << r.trial << ": " << r.description;
  EXPECT_EQ(subject_of("35_01"), "35");
}

DatasetConfig bandai_config() {
  DatasetConfig c;
  c.data_root = test::kBandai;
  c.release = "bandai";
  return c;
}

TEST(Bandai, DatasetLoadsWalkAndRunSplitByTrial) {
  const Dataset ds = Dataset::load(bandai_config());
  const auto count = [](const std::string& label) { return test::raw_index_count(5, label, "bandai", test::kBandai); };
  const int walks = count("walk"), runs = count("run");
  ASSERT_GT(walks, 1);
  ASSERT_GT(runs, 1);
  ASSERT_EQ(ds.rows.size(), static_cast<size_t>(walks + runs));
  EXPECT_EQ(ds.train_trials.size() + ds.test_trials.size(), ds.rows.size());
  const std::set<std::string> tested(ds.test_trials.begin(), ds.test_trials.end());
  for (const std::string& t : ds.train_trials) EXPECT_FALSE(tested.count(t)) << t;
  std::map<std::string, int> test_labels;
  for (const IndexRow& r : ds.rows) {
    EXPECT_FALSE(r.style.empty()) << r.trial;
    test_labels[r.label] += tested.count(r.trial);
  }
  EXPECT_EQ(test_labels["walk"], std::lround(0.2 * walks));
  EXPECT_EQ(test_labels["run"], std::lround(0.2 * runs));
  // 30 fps data at 30 fps: one clip per trial; 7 root features + 20 joints x 3 rotations.
  EXPECT_EQ(ds.train.size(), ds.train_trials.size());
  EXPECT_EQ(ds.layout.dim(), 7 + 20 * 3);
  EXPECT_EQ(ds.layout.skeleton.joints[0].name, "Hips");
}

TEST(Bandai, TheDefaultReleaseOnItsRootNamesTheReleasesThere) {
  DatasetConfig c;
  c.data_root = test::kBandai;
  try {
    Dataset::load(c);
    ADD_FAILURE() << "release mb loaded from the bandai index";
  } catch (const NotFound& e) {
    EXPECT_NE(std::string(e.what()).find("no trials with release 'mb' and labels 'walk,run' (its releases: bandai)"),
              std::string::npos) << e.what();
  }
}

TEST(Bandai, SubjectsAreTheTwoSets) {
  DatasetConfig c = bandai_config();
  c.labels = {"run"};
  int set1 = 0;
  for (const IndexRow& r : bandai_rows()) set1 += r.label == "run" && subject_of(r.trial) == "dataset-1";
  c.test_subjects = {"dataset-1"};
  const Dataset held_out = Dataset::load(c);
  int held = 0;
  for (const std::string& t : held_out.test_trials) held += subject_of(t) == "dataset-1";
  ASSERT_GT(set1, 0);
  EXPECT_EQ(held, set1);
  for (const std::string& t : held_out.train_trials) EXPECT_EQ(subject_of(t), "dataset-2") << t;
  c.test_subjects = {};
  c.exclude_subjects = {"dataset-1"};
  const Dataset excluded = Dataset::load(c);
  for (const IndexRow& r : excluded.rows) EXPECT_EQ(subject_of(r.trial), "dataset-2") << r.trial;
  EXPECT_EQ(excluded.rows.size() + set1, held_out.rows.size());
}

TEST(Bandai, MirroredClipsAreRefusedForItsRig) {
  const Motion m = read_trial(test::kBandai, first_take("walk"));
  EXPECT_FALSE(mirror_keeps_rig(m.skeleton));
  const std::vector<int> pair = mirror_pairs(m.skeleton);
  EXPECT_EQ(pair[m.skeleton.find("Foot_L")], m.skeleton.find("Foot_R"));
  EXPECT_EQ(pair[m.skeleton.find("Hips")], m.skeleton.find("Hips"));
  // The mirror itself is exact on its mirrored rig: FK with x negated and the sides exchanged.
  const std::vector<double> p = joint_positions(m), q = joint_positions(mirror(m));
  const size_t n = m.skeleton.joints.size();
  double worst = 0;
  for (int f = 0; f < m.frames; ++f)
    for (size_t j = 0; j < n; ++j) {
      const double* a = &p[(f * n + pair[j]) * 3];
      const double* b = &q[(f * n + j) * 3];
      worst = std::max(worst, std::hypot(a[0] + b[0], a[1] - b[1], a[2] - b[2]));
    }
  EXPECT_LT(worst, 1e-9);
  DatasetConfig c = bandai_config();
  c.labels = {"dash"};
  c.mirror = true;
  EXPECT_THROW(Dataset::load(c), InvalidArgument);
  EXPECT_TRUE(mirror_keeps_rig(read_bvh(test::kCmu + "/mb/07/07_05.bvh").skeleton));
  EXPECT_TRUE(mirror_keeps_rig(read_bvh(test::kCmu + "/daz/35/35_01.bvh").skeleton));
}

class BandaiBadFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("bandai-bad-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_ / "set2");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  // An index of one bandai take holding `text`; loads it as the dataset would.
  void load(const std::string& text) {
    std::ofstream(dir_ / "index.tsv") << "trial\trelease\tfile\tskeleton\tframes\tlabel\tdescription\n"
                                         "dataset-2_walk_normal_001\tbandai\tset2/dataset-2_walk_normal_001.bvh\t\t1\twalk\twalk, normal style\n";
    std::ofstream(dir_ / "set2/dataset-2_walk_normal_001.bvh") << text;
    DatasetConfig c;
    c.data_root = dir_.string();
    c.release = "bandai";
    c.labels = {"walk"};
    Dataset::load(c);
  }
  std::filesystem::path dir_;
};

TEST_F(BandaiBadFile, ATruncatedTakeIsAParseErrorNamingTheFile) {
  const std::string real = read_file(test::kBandai + "/" + first_take("walk").file);
  try {
    load(real.substr(0, real.size() / 2));
    ADD_FAILURE() << "a truncated take loaded";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("set2/dataset-2_walk_normal_001.bvh:"), std::string::npos) << e.what();
  }
}

TEST_F(BandaiBadFile, AStretchingJointIsAParseErrorNamingFileJointAndFrame) {
  try {
    load(test::six_channel_bvh({"0 0 0 0 0 0  1 90 2 80 2 -1  0 -40 0 5 0 0  0 -45 0 -10 0 0",
                          "0 0 0 0 0 0  1 90 2 80 2 -1  0 -41 0 5 0 0  0 -45 0 -10 0 0"}));
    ADD_FAILURE() << "a stretching Leg loaded";
  } catch (const ParseError& e) {
    const std::string msg = e.what();
    for (const char* want : {"set2/dataset-2_walk_normal_001.bvh: joint Leg", "frame 2"})
      EXPECT_NE(msg.find(want), std::string::npos) << want << " in: " << msg;
  }
}

TEST_F(BandaiBadFile, ATakeWithNoFramesIsAParseError) {
  EXPECT_THROW(load(test::six_channel_bvh({})), ParseError);
}

}  // namespace
}  // namespace motion
