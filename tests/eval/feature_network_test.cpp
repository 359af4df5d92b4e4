// The feature network on real data: it learns actions from a tiny subset, and survives storage.
#include "model/eval/feature_network.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/toml_file.h"
#include "model/eval/evaluator_builder.h"
#include "model/eval/evaluator_training.h"
#include "model/eval/real_data.h"
#include "tests/temp_path.h"

namespace motion::eval {
namespace {

const std::vector<std::string> kLabels = {"walk", "climb", "dance"};

const LabelledData& data() {
  static const LabelledData d = load_labelled_data(MOTION_DATA_DIR "/cmu", "mb", kLabels, 30, DatasetConfig{});
  return d;
}

FeatureNetworkConfig config_for(const LabelledData& d) {
  FeatureNetworkConfig c;
  c.joints = static_cast<int>(d.layout.skeleton.joints.size());
  c.window = 32;
  c.labels = kLabels;
  for (const Joint& j : d.layout.skeleton.joints) c.joint_names.push_back(j.name);
  c.frame = window_frame_for(d.layout.skeleton);
  return c;
}

TEST(FeatureNetwork, SplitKeepsTrialsApart) {
  for (const std::string& t : data().test_trials)
    EXPECT_FALSE(std::count(data().train_trials.begin(), data().train_trials.end(), t)) << t;
  EXPECT_FALSE(data().test_trials.empty());
}

TEST(FeatureNetwork, TrainsOnATinySubsetClearlyAboveChance) {
  const LabelledData& d = data();
  const FeatureNetworkConfig c = config_for(d);
  // Tiny: two training trials (one resampling phase each) per label.
  std::vector<LabelledClip> train;
  std::map<std::string, std::set<std::string>> trials;
  for (const PositionClip& clip : d.train) {
    auto& seen = trials[clip.label];
    if (seen.size() >= 2 && !seen.count(clip.trial)) continue;
    if (!seen.insert(clip.trial).second) continue;
    train.push_back({clip, static_cast<int>(std::find(kLabels.begin(), kLabels.end(), clip.label) - kLabels.begin())});
  }
  ASSERT_EQ(train.size(), 6u);
  const WindowSet test = labelled_windows(d.test, kLabels, c.window, 32, c.frame);
  ASSERT_GT(test.count(), 20);
  FeatureNetwork net(c, 3);
  const double before = classify_report(net, test).balanced_accuracy;
  EvaluatorTrainingConfig tc;
  tc.steps = 120;
  tc.batch = 32;
  tc.seed = 3;
  const ClassifierReport r = train_evaluator(net, train, test, tc, nullptr);
  // Chance is 1/3; on unseen trials the network must do clearly better and better than untrained.
  EXPECT_GT(r.balanced_accuracy, 0.6) << "untrained " << before;
  EXPECT_GT(r.balanced_accuracy, before + 0.15);
  int total = 0;
  for (const auto& row : r.confusion)
    for (int v : row) total += v;
  EXPECT_EQ(total, test.count());
}

TEST(FeatureNetwork, SaveLoadGivesTheSameFeatures) {
  const LabelledData& d = data();
  const FeatureNetworkConfig c = config_for(d);
  FeatureNetwork net(c, 5);
  const WindowSet w = labelled_windows({d.test.front()}, kLabels, c.window, 16, c.frame);
  ASSERT_GT(w.count(), 0);
  const auto dir = test::temp_path("motion_eval_feature_net_test");
  std::filesystem::remove_all(dir);
  net.save(dir.string(), {{"version", "test-v1"}});
  const FeatureNetwork loaded = FeatureNetwork::load(dir.string());
  EXPECT_EQ(loaded.manifest().at("version"), "test-v1");
  EXPECT_EQ(loaded.config().labels, kLabels);
  EXPECT_EQ(loaded.config().frame.left_hip, c.frame.left_hip);
  const FeatureSet a = net.features(w), b = loaded.features(w);
  ASSERT_EQ(a.dim, 30);
  ASSERT_EQ(a.values.size(), b.values.size());
  for (size_t i = 0; i < a.values.size(); ++i) EXPECT_FLOAT_EQ(a.values[i], b.values[i]);
  for (float v : a.values) EXPECT_LE(std::abs(v), 1.0f);  // tanh features
  std::filesystem::remove_all(dir);
}

TEST(FeatureNetwork, BadInputIsAClearError) {
  const FeatureNetworkConfig c = config_for(data());
  FeatureNetwork net(c, 1);
  WindowSet wrong;
  wrong.length = 10;
  wrong.joints = c.joints;
  wrong.values.assign(static_cast<size_t>(10) * c.joints * 3, 0.f);
  wrong.label = {0};
  wrong.trial = {"x"};
  EXPECT_THROW(net.features(wrong), InvalidArgument);
  EXPECT_THROW(FeatureNetwork::load("/nonexistent/evaluator"), NotFound);
  const auto dir = test::temp_path("motion_eval_bad_manifest_test");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "manifest.json") << "{\"format\": \"motion-evaluator\", \"format_version\": 1, \"config\": {}}";
  EXPECT_THROW(FeatureNetwork::load(dir.string()), ParseError);
  std::ofstream(dir / "manifest.json") << "not json";
  EXPECT_THROW(FeatureNetwork::load(dir.string()), ParseError);
  std::filesystem::remove_all(dir);
}

TEST(FeatureNetwork, ShippedEvaluatorTellsWalkFromRunOnTheModelsTestSplit) {
  const FeatureNetwork net = FeatureNetwork::load(MOTION_SOURCE_DIR "/models/evaluator");
  EXPECT_EQ(net.config().window, 32);
  EXPECT_EQ(net.config().fps, 30);
  // The walk/run test trials it recorded are the models' split (a walk/run Dataset, seed 1).
  const LabelledData d = load_labelled_data(MOTION_DATA_DIR "/cmu", "mb", {"walk", "run"}, 30, DatasetConfig{});
  const auto recorded = net.manifest().at("data").at("test_trials").get<std::vector<std::string>>();
  for (const std::string& t : d.test_trials)
    EXPECT_TRUE(std::count(recorded.begin(), recorded.end(), t)) << t;
  const WindowSet test = labelled_windows(d.test, net.config().labels, 32, 8, net.config().frame);
  const ClassifierReport r = classify_report(net, test);
  // Both recalls: an evaluator that always answers walk has a walk recall of 1.
  for (const char* label : {"walk", "run"}) {
    const auto i = std::find(net.config().labels.begin(), net.config().labels.end(), label) -
                   net.config().labels.begin();
    ASSERT_LT(static_cast<size_t>(i), net.config().labels.size()) << label;
    ASSERT_GT(r.windows_per_label[i], 0) << label;
    const double recall = double(r.confusion[i][i]) / r.windows_per_label[i];
    std::printf("%s recall %.3f over %d windows\n", label, recall, int(r.windows_per_label[i]));
    EXPECT_GT(recall, 0.8) << label;
  }
}

// The daz feature network holds out what the shipped model holds out: trained on none of its
// validation or test trials (FID on validation would be measured in a space fitted to them), and
// the split it records is the one its recipe's [data] table gives.
TEST(FeatureNetwork, DazEvaluatorNeverSawTheShippedModelsHeldOutTrials) {
  const FeatureNetwork net = FeatureNetwork::load(MOTION_SOURCE_DIR "/models/evaluator-daz");
  std::ifstream in(MOTION_SOURCE_DIR "/models/default/manifest.json");
  const nlohmann::json model = nlohmann::json::parse(in);
  ASSERT_EQ(model.at("config").at("data").at("release"), "daz");
  const auto recorded = net.manifest().at("data").at("train_trials").get<std::vector<std::string>>();
  for (const char* part : {"validation_trials", "test_trials"}) {
    const auto held_out = model.at("split").at(part).get<std::vector<std::string>>();
    ASSERT_FALSE(held_out.empty()) << part;
    for (const std::string& t : held_out) EXPECT_FALSE(std::count(recorded.begin(), recorded.end(), t)) << part << " " << t;
  }
  DatasetConfig split;
  read_toml_file(MOTION_SOURCE_DIR "/models/default.toml").at("data").get_to(split);
  const LabelledData d = load_labelled_data(MOTION_DATA_DIR "/cmu", "daz", net.config().labels, 30, split);
  EXPECT_EQ(d.train_trials, recorded);
}

// evaluator-bandai holds out what the Bandai-Namco recipe holds out: its validation and test takes.
TEST(FeatureNetwork, BandaiEvaluatorNeverSawTheRecipesHeldOutTakes) {
  const FeatureNetwork net = FeatureNetwork::load(MOTION_SOURCE_DIR "/models/evaluator-bandai");
  DatasetConfig recipe;
  read_toml_file(MOTION_SOURCE_DIR "/models/bandai.toml").at("data").get_to(recipe);
  recipe.data_root = MOTION_DATA_DIR "/bandai";
  const Dataset ds = Dataset::load(recipe);
  const auto recorded = net.manifest().at("data").at("train_trials").get<std::vector<std::string>>();
  ASSERT_FALSE(recorded.empty());
  for (const auto* held_out : {&ds.validation_trials, &ds.test_trials}) {
    ASSERT_FALSE(held_out->empty());
    for (const std::string& t : *held_out) EXPECT_FALSE(std::count(recorded.begin(), recorded.end(), t)) << t;
  }
}

}  // namespace
}  // namespace motion::eval
