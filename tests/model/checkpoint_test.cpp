// Checkpoints: save -> load gives identical outputs; malformed checkpoints give clear errors;
// the generator validates seeds and keeps sessions independent of their batch.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <string>

#include <unistd.h>

#include "model/data/data_licence.h"
#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/net/motion_vae.h"
#include "model/train/checkpoint.h"
#include "model/train/trainer.h"
#include "tests/run_tool.h"
#include "tiny_config.h"

namespace motion {
namespace {

namespace fs = std::filesystem;

// One tiny trained checkpoint per skeleton, shared by the tests (built once).
class CheckpointTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs each test of this suite as its own process, in parallel.
    root_ = fs::path(::testing::TempDir()) / ("model_checkpoint_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    for (const char* release : {"mb", "daz"}) {
      TrainConfig c = testing::tiny_config(release);
      Trainer(c, Dataset::load(c.data)).run((root_ / release).string(), nullptr);
    }
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static fs::path copy_of(const std::string& release, const std::string& name) {
    const fs::path dir = root_ / name;
    fs::remove_all(dir);
    fs::copy(root_ / release, dir);
    return dir;
  }
  static nlohmann::json manifest(const fs::path& dir) {
    std::ifstream in(dir / "manifest.json");
    return nlohmann::json::parse(in);
  }
  static void write_manifest(const fs::path& dir, const nlohmann::json& m) {
    std::ofstream(dir / "manifest.json") << m.dump();
  }
  // The error message of loading `dir`, which must throw E.
  template <class E>
  static std::string load_error(const fs::path& dir) {
    try {
      load_generator(dir.string(), 1);
    } catch (const E& e) {
      return e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "unexpected exception type: " << e.what();
      return "";
    }
    ADD_FAILURE() << "loading " << dir << " did not throw";
    return "";
  }
  static fs::path root_;
};
fs::path CheckpointTest::root_;

std::vector<std::vector<float>> run(const Generator& g, int frames, OutputFormat format) {
  std::vector<SessionState> states;
  for (int i = 0; i < 4; ++i) {
    Seed s;
    states.push_back(g.start(s, 7 + i, 1.0f, StyleMode::kCurrent, format));
  }
  std::vector<SessionState*> batch;
  for (auto& s : states) batch.push_back(&s);
  std::vector<std::vector<float>> out;
  for (int f = 0; f < frames; ++f) g.step(batch, out);
  return out;
}

TEST_F(CheckpointTest, SaveLoadGivesIdenticalOutputs) {
  // Module level: parameters written and read back give the same forward pass.
  ModelSpec spec = read_model_spec((root_ / "mb").string());
  const PoseShape shape = PoseShape::make(spec.layout.joint_of, spec.normalizer.constant);
  MotionVae a(spec.train.model, shape), b(spec.train.model, shape);
  torch::serialize::OutputArchive archive;
  add_module(archive, *a, "vae");
  const std::string path = (root_ / "module.pt").string();
  archive.save_to(path);
  load_module(path, *b, "vae");
  auto x = torch::randn({3, shape.dim});
  auto eps = torch::randn({3, spec.train.model.latent});
  EXPECT_TRUE(torch::equal(a->forward(x, x, x, eps).next, b->forward(x, x, x, eps).next));
  // Checkpoint level: re-saving a loaded checkpoint changes nothing a generator sees.
  auto trainer = Trainer::resume((root_ / "mb").string());
  const fs::path again = root_ / "mb_resaved";
  trainer->save(again.string());
  EXPECT_EQ(run(*load_generator((root_ / "mb").string(), 1), 5, OutputFormat::kFeatures),
            run(*load_generator(again.string(), 1), 5, OutputFormat::kFeatures));
}

// The manifest names the commit the trainer was built from, wherever it is run from.
TEST_F(CheckpointTest, ManifestRecordsTheBuildsCommit) {
  std::string head;
  if (test::run_tool("git", "-C '" MOTION_SOURCE_DIR "' rev-parse HEAD", head) != 0 || head.size() < 40)
    GTEST_SKIP() << "the source tree is not a git checkout";
  const fs::path cwd = fs::current_path(), out = root_ / "mb_elsewhere";
  fs::current_path(fs::temp_directory_path());
  Trainer::resume((root_ / "mb").string())->save(out.string());
  fs::current_path(cwd);
  const std::string commit = read_model_spec(out.string()).manifest.at("git_commit").get<std::string>();
  EXPECT_EQ(commit.substr(0, 40), head.substr(0, 40));
  EXPECT_TRUE(commit.size() == 40 || commit.substr(40) == "-dirty") << commit;
}

// The manifest's floats (seed clips, normaliser, limits) print as short decimals and read back as
// the same floats: the seeds' 1e-5 rounding keeps the file small.
TEST_F(CheckpointTest, ManifestFloatsAreShortAndReadBackExactly) {
  TrainConfig c = testing::tiny_config("mb");
  const Dataset data = Dataset::load(c.data);
  const ModelSpec spec = read_model_spec((root_ / "mb").string());
  EXPECT_EQ(spec.normalizer.mean, data.normalizer.mean);
  EXPECT_EQ(spec.normalizer.std, data.normalizer.std);
  const nlohmann::json m = manifest(root_ / "mb");
  // nlohmann's printer gives the shortest round-trip decimal for nearly every double (a few print 17
  // digits); each float widened to double printed 17-19 characters.
  const nlohmann::json& features = m.at("seeds").at(0).at("features");
  const double chars_per_value = static_cast<double>(features.dump().size()) / features.size();
  EXPECT_LT(chars_per_value, 10.0);
  // The seed reads back as the writer's float: the test clip rounded to 1e-5.
  const std::vector<float>& clip = data.test.front().values;
  ASSERT_EQ(spec.seeds.front().clip.values.size(), clip.size());
  for (size_t i = 0; i < clip.size(); ++i)
    ASSERT_EQ(spec.seeds.front().clip.values[i], std::round(clip[i] * 1e5f) / 1e5f) << i;
}

TEST_F(CheckpointTest, MissingFilesAreNamed) {
  EXPECT_NE(load_error<NotFound>(root_ / "no_such_model").find("does not exist"), std::string::npos);
  const fs::path no_manifest = copy_of("mb", "no_manifest");
  fs::remove(no_manifest / "manifest.json");
  EXPECT_NE(load_error<NotFound>(no_manifest).find("manifest.json"), std::string::npos);
  const fs::path no_weights = copy_of("mb", "no_weights");
  fs::remove(no_weights / "weights.pt");
  EXPECT_NE(load_error<NotFound>(no_weights).find("weights.pt"), std::string::npos);
}

TEST_F(CheckpointTest, TruncatedWeightsAreAParseError) {
  const fs::path dir = copy_of("mb", "truncated");
  fs::resize_file(dir / "weights.pt", fs::file_size(dir / "weights.pt") / 2);
  const std::string message = load_error<ParseError>(dir);
  EXPECT_NE(message.find("weights.pt"), std::string::npos) << message;
}

TEST_F(CheckpointTest, WrongShapesNameTheTensor) {
  const fs::path dir = copy_of("mb", "wrong_shapes");
  nlohmann::json m = manifest(dir);
  m["config"]["model"]["decoder_channels"] = {6, 6, 6, 6, 6, 6, 6};
  write_manifest(dir, m);
  const std::string message = load_error<ParseError>(dir);
  EXPECT_NE(message.find("decoder.project.weight"), std::string::npos) << message;
  EXPECT_NE(message.find("shape"), std::string::npos) << message;
}

TEST_F(CheckpointTest, ManifestOfAnotherSkeletonIsRejected) {
  const fs::path dir = copy_of("mb", "other_skeleton");
  nlohmann::json m = manifest(dir);
  const nlohmann::json daz = manifest(root_ / "daz");
  m["skeleton"] = daz["skeleton"];
  m["channels"] = daz["channels"];
  write_manifest(dir, m);
  const std::string message = load_error<ParseError>(dir);
  EXPECT_NE(message.find("features.names"), std::string::npos) << message;
  // Swapping the whole manifest leaves the weights of the mb skeleton: their shapes disagree.
  const fs::path swapped = copy_of("mb", "swapped_manifest");
  fs::copy_file(root_ / "daz" / "manifest.json", swapped / "manifest.json",
                fs::copy_options::overwrite_existing);
  EXPECT_NE(load_error<ParseError>(swapped).find("shape"), std::string::npos);
}

TEST_F(CheckpointTest, MalformedManifestFieldsAreNamed) {
  const fs::path dir = copy_of("mb", "bad_manifest");
  nlohmann::json m = manifest(dir);
  m.erase("normalizer");
  write_manifest(dir, m);
  EXPECT_NE(load_error<ParseError>(dir).find("normalizer"), std::string::npos);
  std::ofstream(dir / "manifest.json") << "{\"format\": 1, ";
  EXPECT_NE(load_error<ParseError>(dir).find("not valid JSON"), std::string::npos);
  m = manifest(root_ / "mb");
  m["normalizer"]["std"][3] = 0;
  write_manifest(dir, m);
  EXPECT_NE(load_error<ParseError>(dir).find("channel 3"), std::string::npos);
  m = manifest(root_ / "mb");
  m["config"]["model"]["variant"] = "transformer";
  write_manifest(dir, m);
  EXPECT_NE(load_error<ParseError>(dir).find("transformer"), std::string::npos);
}

// The manifest records the data a model was trained on and whether they allow commercial use;
// a manifest written before it did is read as trained on its [data] release's source.
TEST_F(CheckpointTest, ManifestRecordsItsDataSources) {
  const nlohmann::json m = manifest(root_ / "mb");
  ASSERT_EQ(m.at("data_sources").size(), 1u);
  EXPECT_EQ(m.at("data_sources")[0].at("release"), "mb");
  EXPECT_EQ(m.at("data_sources")[0].at("licence"), data_source("mb").licence);
  EXPECT_EQ(m.at("data_sources")[0].at("attribution"), data_source("mb").attribution);
  EXPECT_EQ(m.at("commercial_use"), true);
  const auto info = load_generator((root_ / "mb").string(), 1)->info();
  ASSERT_EQ(info.data_sources.size(), 1u);
  EXPECT_EQ(info.data_sources[0].licence, data_source("mb").licence);
  const fs::path old = copy_of("mb", "before_data_sources");
  nlohmann::json o = m;
  o.erase("data_sources");
  o.erase("commercial_use");
  write_manifest(old, o);
  const ModelSpec spec = read_model_spec(old.string());
  ASSERT_EQ(spec.data_sources.size(), 1u);
  EXPECT_EQ(spec.data_sources[0].release, "mb");
}

// Every way a manifest's data sources can be wrong is a ParseError naming the manifest and the
// release: a release nobody knows the licence of, terms that are not the table's, a list that
// leaves out the data trained on, a commercial_use the sources do not allow.
TEST_F(CheckpointTest, WrongDataSourcesAreNamed) {
  const fs::path dir = copy_of("mb", "bad_sources");
  const std::string path = (dir / "manifest.json").string();
  auto error_of = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json m = manifest(root_ / "mb");
    edit(m);
    write_manifest(dir, m);
    return load_error<ParseError>(dir);
  };
  for (const std::string& message : {
           error_of([](nlohmann::json& m) { m["config"]["data"]["release"] = "kinect"; }),
           error_of([](nlohmann::json& m) { m["data_sources"][0]["release"] = "kinect"; })}) {
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("'kinect'"), std::string::npos) << message;
  }
  std::string message = error_of([](nlohmann::json& m) {
    m["config"]["data"]["release"] = "bandai";
    m["data_sources"][0]["release"] = "bandai";  // with CMU's terms
  });
  EXPECT_NE(message.find(path + ": data_sources[0] (bandai)"), std::string::npos) << message;
  EXPECT_NE(message.find("CC-BY-NC-4.0"), std::string::npos) << message;
  message = error_of([](nlohmann::json& m) { m["config"]["data"]["release"] = "daz"; });
  EXPECT_NE(message.find("do not list config.data.release 'daz'"), std::string::npos) << message;
  message = error_of([](nlohmann::json& m) {
    m["config"]["data"]["release"] = "bandai";
    m["data_sources"] = {{{"release", "bandai"}, {"licence", "CC-BY-NC-4.0"}, {"commercial_use", false}}};
  });
  EXPECT_NE(message.find(path + ": commercial_use true disagrees"), std::string::npos) << message;
}

TEST_F(CheckpointTest, SeedsAreValidated) {
  auto g = load_generator((root_ / "mb").string(), 1);
  const ModelInfo& info = g->info();
  Seed s;
  s.kind = Seed::Kind::kDataset;
  s.trial = "99_99";
  EXPECT_THROW(g->start(s, 1, 1, StyleMode::kOnes, OutputFormat::kFeatures), NotFound);
  s.trial = info.seed_trials.at(0);
  s.frame = info.seed_trial_frames.at(0);
  EXPECT_THROW(g->start(s, 1, 1, StyleMode::kOnes, OutputFormat::kFeatures), NotFound);
  s.frame = 0;
  EXPECT_THROW(g->start(s, 1, -1, StyleMode::kOnes, OutputFormat::kFeatures), InvalidArgument);
  EXPECT_THROW(g->start(s, 1, NAN, StyleMode::kOnes, OutputFormat::kFeatures), InvalidArgument);
  Seed pose;
  pose.kind = Seed::Kind::kPose;
  pose.pose.assign(info.channel_names.size() - 1, 0.0);
  EXPECT_THROW(g->start(pose, 1, 1, StyleMode::kOnes, OutputFormat::kChannels), InvalidArgument);
  // A value that is not finite, or beyond kMaxPoseValue: the error names the value and its channel.
  for (double bad : {double(INFINITY), 2 * kMaxPoseValue}) {
    pose.pose.assign(info.channel_names.size(), 0.0);
    pose.pose[5] = bad;
    try {
      g->start(pose, 1, 1, StyleMode::kOnes, OutputFormat::kChannels);
      ADD_FAILURE() << bad << " accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("seed.pose[5] (" + info.channel_names[5] + ")"), std::string::npos)
          << e.what();
    }
  }
}

// seed_clips keeps that many test trials of each label as session seeds; 0 keeps every one.
TEST_F(CheckpointTest, SeedClipsBoundsTheManifestsSeedsPerLabel) {
  TrainConfig c = testing::tiny_config("mb");
  const Dataset ds = Dataset::load(c.data);
  std::map<std::string, std::set<std::string>> test_trials;
  for (const FeatureClip& clip : ds.test) test_trials[clip.label].insert(clip.trial);
  const auto seeds_per_label = [&](int seed_clips) {
    c.seed_clips = seed_clips;
    const nlohmann::json manifest = make_manifest(c, ds);
    std::map<std::string, size_t> n;
    for (const auto& s : manifest.at("seeds")) ++n[s.at("label").get<std::string>()];
    return n;
  };
  const auto all = seeds_per_label(0);
  EXPECT_EQ(all.size(), test_trials.size());
  for (const auto& [label, n] : all) EXPECT_EQ(n, test_trials.at(label).size()) << label;
  const auto one = seeds_per_label(1);
  EXPECT_EQ(one.size(), test_trials.size());
  for (const auto& [label, n] : one) EXPECT_EQ(n, 1u) << label;
}

TEST_F(CheckpointTest, PoseSeedContinuesFromTheGivenPose) {
  auto g = load_generator((root_ / "mb").string(), 1);
  Seed s;
  s.kind = Seed::Kind::kDataset;
  s.trial = g->info().seed_trials.at(0);
  s.frame = 5;
  SessionState state = g->start(s, 3, 1, StyleMode::kCurrent, OutputFormat::kChannels);
  std::vector<std::vector<float>> out;
  std::vector<SessionState*> batch = {&state};
  for (int i = 0; i < 3; ++i) g->step(batch, out);
  const std::vector<float> last = out[0];
  Seed pose;
  pose.kind = Seed::Kind::kPose;
  pose.pose.assign(last.begin(), last.end());
  const SessionState from_pose = g->start(pose, 3, 1, StyleMode::kCurrent, OutputFormat::kChannels);
  const std::vector<float> again = g->output(from_pose);
  ASSERT_EQ(again.size(), last.size());
  // The root position channels agree (angles may come back as an equivalent Euler triple).
  for (size_t i = 0; i < 3; ++i) EXPECT_NEAR(again[i], last[i], 1e-3) << i;
  // Joint positions (which do not care about Euler ambiguity) agree.
  SessionState a = state, b = from_pose;
  a.format = b.format = OutputFormat::kPositions;
  const auto pa = g->output(a), pb = g->output(b);
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_NEAR(pa[i], pb[i], 1e-3) << i;
}

TEST_F(CheckpointTest, BatchDoesNotChangeASession) {
  auto g = load_generator((root_ / "mb").string(), 1);
  const auto together = run(*g, 4, OutputFormat::kFeatures);
  Seed s;
  SessionState alone = g->start(s, 7 + 2, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures);
  std::vector<SessionState*> batch = {&alone};
  std::vector<std::vector<float>> out;
  for (int f = 0; f < 4; ++f) g->step(batch, out);
  for (size_t i = 0; i < out[0].size(); ++i) EXPECT_NEAR(out[0][i], together[2][i], 1e-4);
}

}  // namespace
}  // namespace motion
