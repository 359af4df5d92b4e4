// The generator's filters (model/generate/motion_filters.h): what each does to a pose, the
// projector's database from training, its file and manifest entry, and switching them off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/generate/motion_filters.h"
#include "model/generate/model_spec.h"
#include "model/train/pose_database.h"
#include "model/train/trainer.h"
#include "tiny_config.h"

namespace motion {
namespace {

namespace fs = std::filesystem;

// A normaliser of D channels that leaves values as they are (mean 0, std 1).
Normalizer identity(size_t D) {
  Normalizer z;
  z.mean.assign(D, 0);
  z.std.assign(D, 1);
  z.constant.assign(D, false);
  return z;
}

TEST(Filters, SmoothingKeepsASteadyStepAndDampsJitter) {
  FilterConfig c;
  c.smoothing = 0.5;
  const MotionFilters f(c, {}, 30);
  const Normalizer z = identity(8);
  std::vector<float> before(8, 0), cur(8, 1), next(8, 2);
  double turn = 0;
  ProjectorState followed;
  f.apply(before.data(), cur.data(), next.data(), turn, followed, z);
  for (float v : next) EXPECT_FLOAT_EQ(v, 2);  // the network's own step, kept
  std::vector<float> jitter(8, 0);               // a step back after a step forward
  f.apply(before.data(), cur.data(), jitter.data(), turn, followed, z);
  for (float v : jitter) EXPECT_FLOAT_EQ(v, 1);  // half of -1 and half of +1
}

TEST(Filters, HeadingCorrectionRemovesASteadyTurnAndKeepsAShortOne) {
  FilterConfig c;
  c.heading_seconds = 2;
  const MotionFilters f(c, {}, 30);
  const Normalizer z = identity(8);
  const size_t h = FeatureLayout::kHeadingChange;
  std::vector<float> before(8, 0), cur(8, 0), next(8, 0);
  double mean = 0, heading = 0;
  ProjectorState followed;
  for (int t = 0; t < 30 * 60; ++t) {  // a minute of 0.01 rad per frame (17 deg/s)
    next[h] = 0.01f;
    f.apply(before.data(), cur.data(), next.data(), mean, followed, z);
    if (t >= 30 * 50) heading += next[h];
  }
  EXPECT_NEAR(mean, 0.01, 1e-5);
  EXPECT_LT(std::abs(heading), 0.01 * 300 * 0.01);  // the last 10 s turn < 1% of the raw turn
  // A turn of one frame passes almost whole (the mean of 60 frames moves by a 60th).
  next[h] = 0.2f;
  f.apply(before.data(), cur.data(), next.data(), mean, followed, z);
  EXPECT_NEAR(next[h], 0.2 - 0.01 - (0.2 - 0.01) / 60, 1e-5);
}

TEST(Filters, BadConfigsAreRefusedByName) {
  FilterConfig c;
  c.projection = 1.5;
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = {};
  c.smoothing = 1;
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = {};
  c.projection = 0.5;
  try {
    MotionFilters(c, {}, 30);
    FAIL() << "projection without a database must be refused";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("pose database"), std::string::npos) << e.what();
  }
}

// Two clips stored every third frame, one channel whose value is the clip's time (clip 0: 1, 4,
// 7, 10; clip 1: 101, 104, ...), searched by (pose, pose change) with the identity basis.
PoseDatabase clock_database() {
  PoseDatabase db;
  db.channels = {0};
  db.mean = {0, 0};
  db.basis = {1, 0, 0, 1};
  for (int clip : {0, 1})
    for (int t = 1; t <= 10; t += 3) {
      const float v = static_cast<float>(100 * clip + t);
      db.keys.insert(db.keys.end(), {v, 1});
      db.poses.push_back(v);
      db.next.push_back(v + 1);
      db.clip.push_back(clip);
    }
  return db;
}

// A network that stands still (its next pose is its current one), fully pulled: searched every
// frame, the state settles on its match's successor (the glide of docs/MODEL.md, "Projection");
// following, it plays the clip on frame by frame, interpolated between stored frames, and
// searches again after projection_interval frames among frames that far from their clip's end.
TEST(Filters, FollowingPlaysTheMatchedClipOn) {
  const Normalizer z = identity(4);
  for (int interval : {0, 6}) {
    FilterConfig c;
    c.projection = 1;
    c.projection_stride = 3;
    c.projection_interval = interval;
    const MotionFilters f(c, clock_database(), 30);
    std::vector<float> before(4, 0), cur(4, 0), next(4);
    cur[0] = 1;
    double turn = 0;
    ProjectorState followed;
    std::vector<float> shown;
    for (int t = 0; t < 12; ++t) {
      next = cur;
      f.apply(before.data(), cur.data(), next.data(), turn, followed, z);
      shown.push_back(next[0]);
      before = cur;
      cur = next;
    }
    // A state following what this database lacks (another model's frame or offset) searches.
    for (ProjectorState stranger : {ProjectorState{1000, 0, 0}, ProjectorState{1, 7, 0}}) {
      next = cur;
      f.apply(before.data(), cur.data(), next.data(), turn, stranger, z);
      EXPECT_EQ(stranger.frame, static_cast<int64_t>(f.nearest(cur.data(), before.data())));
      EXPECT_EQ(stranger.offset, 0);
    }
    if (interval == 0)
      EXPECT_EQ(shown, std::vector<float>(12, 2));
    else  // 6 frames on, a search finds time 4 (not 7: too near its clip's end to be searched)
      EXPECT_EQ(shown, (std::vector<float>{2, 3, 4, 5, 6, 7, 5, 6, 7, 8, 9, 10}));
  }
}

TEST(Filters, FollowingNeedsEachFramesClip) {
  FilterConfig c;
  c.projection = 0.5;
  c.projection_interval = 10;
  PoseDatabase db = clock_database();
  db.clip.clear();
  try {
    MotionFilters(c, db, 30);
    FAIL() << "following without clip numbers must be refused";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("projection_interval"), std::string::npos) << e.what();
  }
  // An interval longer than every clip leaves nothing to search.
  c.projection_interval = 100;
  try {
    MotionFilters(c, clock_database(), 30);
    FAIL() << "an interval no clip can follow must be refused";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("projection_interval 100"), std::string::npos) << e.what();
  }
  // A written database reads back with its clips; a clip tensor of the wrong length is refused.
  std::vector<NativeTensor> tensors = encode_pose_database(clock_database());
  EXPECT_EQ(decode_pose_database(tensors, 4, "db").clip, clock_database().clip);
  tensors.back().values.pop_back();
  tensors.back().shape = {7};
  EXPECT_THROW(decode_pose_database(tensors, 4, "db"), ParseError);
}

// One tiny daz model trained with every filter on, shared by the tests below.
// The plain scan the blocked search replaced: the first frame of smallest distance.
size_t plain_nearest(const PoseDatabase& db, const std::vector<float>& pose, const std::vector<float>& previous) {
  const size_t M = db.channels.size(), K = db.rank(), N = db.frames();
  std::vector<float> key(2 * M), projected(K), distance(N, 0.0f);
  for (size_t m = 0; m < M; ++m) {
    key[m] = pose[db.channels[m]] - db.mean[m];
    key[M + m] = (pose[db.channels[m]] - previous[db.channels[m]]) - db.mean[M + m];
  }
  for (size_t k = 0; k < K; ++k) {
    float sum = 0;
    for (size_t i = 0; i < 2 * M; ++i) sum += db.basis[k * 2 * M + i] * key[i];
    projected[k] = sum;
  }
  for (size_t n = 0; n < N; ++n)
    for (size_t k = 0; k < K; ++k) {
      const float e = db.keys[n * K + k] - projected[k];
      distance[n] += e * e;
    }
  return std::min_element(distance.begin(), distance.end()) - distance.begin();
}

// Over 3 blocks of 64 frames and a tail of 8: random bases and queries, and queries on a key that
// frames 20 and 150 share (with the identity basis), where the first must win. Then keys shaped
// as the projector's (32 PCA dimensions of falling variance along a smooth path, 3,000 frames)
// and queries near a random frame, where the search skips most blocks after their first
// dimensions.
TEST(Filters, NearestIsThePlainScansFirstSmallest) {
  std::mt19937 rng(7);
  std::normal_distribution<float> g;
  auto fill = [&](std::vector<float>& v, size_t n) {
    v.resize(n);
    for (float& x : v) x = g(rng);
  };
  for (int kind : {0, 1, 2}) {
    const bool identity = kind != 0, pca = kind == 2;
    const size_t M = pca ? 16 : 3, K = identity ? 2 * M : 5, N = pca ? 3000 : 200;
    PoseDatabase db;
    for (size_t m = 0; m < M; ++m) db.channels.push_back(static_cast<int>(2 * m + 1));
    fill(db.mean, 2 * M);
    fill(db.basis, K * 2 * M);
    fill(db.keys, N * K);
    fill(db.poses, N * M);
    fill(db.next, N * M);
    if (identity) {
      std::fill(db.mean.begin(), db.mean.end(), 0.0f);
      std::fill(db.basis.begin(), db.basis.end(), 0.0f);
      for (size_t k = 0; k < K; ++k) db.basis[k * 2 * M + k] = 1;
    }
    if (pca)  // frame n on a loop through dimension k at frequency k + 1, amplitude 1 / (k + 1)
      for (size_t n = 0; n < N; ++n)
        for (size_t k = 0; k < K; ++k)
          db.keys[n * K + k] = std::sin(0.01f * (k + 1) * n + k) / (k + 1) + 0.01f * g(rng);
    else
      std::copy_n(db.keys.begin() + 20 * K, K, db.keys.begin() + 150 * K);
    FilterConfig c;
    c.projection = 0.5;
    const MotionFilters f(c, db, 30);
    for (int q = 0; q < 100; ++q) {
      std::vector<float> pose(2 * M + 2), previous(2 * M + 2);
      for (float& x : pose) x = g(rng);
      for (float& x : previous) x = g(rng);
      // With the identity basis the key is (pose, pose - previous) on the channels: put it on a
      // frame's key (frame 20's, which frame 150 shares; or a random one, give or take 0.05).
      const size_t target = pca ? rng() % N : 20;
      if (identity)
        for (size_t m = 0; m < M; ++m) {
          const float noise = pca ? 0.05f * g(rng) : 0.0f;
          pose[db.channels[m]] = db.keys[target * K + m] + noise;
          previous[db.channels[m]] = pose[db.channels[m]] - db.keys[target * K + M + m];
        }
      const size_t plain = plain_nearest(db, pose, previous);
      if (kind == 1) {
        ASSERT_EQ(plain, 20u);
      }
      EXPECT_EQ(f.nearest(pose.data(), previous.data()), plain) << "kind " << kind << ", query " << q;
    }
  }
}

class TrainedFilters : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::path(::testing::TempDir()) / ("model_filters_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    config_ = testing::tiny_config("daz");
    config_.filters.smoothing = 0.3;
    config_.filters.projection = 1;  // snap: every pose's searched channels are a database pose
    config_.filters.projection_rank = 8;
    config_.filters.projection_stride = 3;
    config_.filters.heading_seconds = 2;
    config_.filters.output_smoothing = 0.5;
    config_.filters.foot_lock_halflife = 0.1;
    Trainer(config_, Dataset::load(config_.data)).run((root_ / "m").string(), nullptr);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static std::vector<std::vector<float>> roll(const Generator& g, int frames) {
    Seed seed;
    seed.kind = Seed::Kind::kDataset;
    seed.trial = g.info().seed_trials.front();
    SessionState s = g.start(seed, 7, 1, StyleMode::kCurrent, OutputFormat::kFeatures);
    std::vector<std::vector<float>> out(1), poses;
    for (int t = 0; t < frames; ++t) {
      g.step({&s}, out);
      poses.push_back(s.current);  // the state (the output trails it: output_smoothing)
    }
    return poses;
  }
  static inline fs::path root_;
  static inline TrainConfig config_;
};

TEST_F(TrainedFilters, CheckpointHoldsTheDatabaseOfTheTrainingSplit) {
  const ModelSpec spec = read_model_spec((root_ / "m").string());
  const PoseDatabase& db = spec.pose_database;
  ASSERT_GT(db.frames(), 0u);
  EXPECT_EQ(db.rank(), 8u);
  // Every third frame from frame 1 of each phase-0 train clip (mirrored copies included).
  const Dataset ds = Dataset::load(config_.data);
  size_t expected = 0;
  for (const FeatureClip& c : ds.train)
    if (c.phase == 0 && c.frames > 2) expected += (c.frames - 2 + 2) / 3;
  EXPECT_EQ(db.frames(), expected);
  // Each frame's clip, numbered in order: one number per phase-0 train clip.
  ASSERT_EQ(db.clip.size(), db.frames());
  EXPECT_TRUE(std::is_sorted(db.clip.begin(), db.clip.end()));
  EXPECT_EQ(db.clip.back() - db.clip.front() + 1,
            std::count_if(ds.train.begin(), ds.train.end(), [](const FeatureClip& c) { return c.phase == 0 && c.frames > 2; }));
  // The root's path is never pulled, constant channels are not searched.
  for (int c : db.channels) {
    EXPECT_FALSE(c >= FeatureLayout::kPathBegin && c < FeatureLayout::kPathBegin + FeatureLayout::kPathSize);
    EXPECT_FALSE(spec.normalizer.constant[c]);
  }
  EXPECT_EQ(spec.manifest.at("pose_database").at("frames"), db.frames());
}

TEST_F(TrainedFilters, ADatabasePoseIsItsOwnNearest) {
  const ModelSpec spec = read_model_spec((root_ / "m").string());
  const PoseDatabase& db = spec.pose_database;
  const MotionFilters f(spec.train.filters, db, 30);
  // Poses of the database with a zero velocity: the key differs from the stored one only in its
  // velocity part, so test with velocity_weight 0 for an exact match.
  FilterConfig c = spec.train.filters;
  c.velocity_weight = 0;
  PoseDatabase same = db;
  for (size_t n = 0; n < same.frames(); ++n) {
    // Rebuild keys without velocity: project (pose - mean) with the first half of the basis.
    const size_t M = db.channels.size(), K = db.rank();
    for (size_t k = 0; k < K; ++k) {
      float sum = 0;
      for (size_t m = 0; m < M; ++m) sum += db.basis[k * 2 * M + m] * (db.poses[n * M + m] - db.mean[m]);
      for (size_t m = 0; m < M; ++m) sum += db.basis[k * 2 * M + M + m] * (0 - db.mean[M + m]);
      same.keys[n * K + k] = sum;
    }
  }
  const MotionFilters g(c, same, 30);
  std::vector<float> pose(spec.layout.dim(), 0);
  for (size_t n : {size_t(0), same.frames() / 2, same.frames() - 1}) {
    for (size_t m = 0; m < db.channels.size(); ++m) pose[db.channels[m]] = db.poses[n * db.channels.size() + m];
    const size_t found = g.nearest(pose.data(), pose.data());
    // Equal poses may repeat (a clip standing still): the found one must be as near.
    for (size_t m = 0; m < db.channels.size(); ++m)
      EXPECT_NEAR(db.poses[found * db.channels.size() + m], pose[db.channels[m]], 1e-4) << n;
  }
}

TEST_F(TrainedFilters, FiltersShapeTheOutputAndSwitchOff) {
  const std::string dir = (root_ / "m").string();
  const ModelSpec spec = read_model_spec(dir);
  const auto filtered = roll(*load_generator(dir, 1, false, true), 30);
  const auto raw = roll(*load_generator(dir, 1, false, false), 30);
  ASSERT_NE(filtered, raw);
  // With projection 1 every searched channel of every pose is the value of a database frame's
  // successor.
  const PoseDatabase& db = spec.pose_database;
  const size_t M = db.channels.size();
  for (const auto& pose : filtered) {
    float nearest = INFINITY;  // of the root's height, the first searched channel
    for (size_t n = 0; n < db.frames(); ++n)
      nearest = std::min(nearest, std::abs(db.next[n * M] - pose[db.channels[0]]));
    EXPECT_LT(nearest, 1e-5);
  }
  // Without the database file the model is refused by name, before any session.
  fs::copy(dir, root_ / "broken", fs::copy_options::recursive);
  fs::remove(root_ / "broken" / kPoseDatabaseFile);
  EXPECT_THROW(load_generator((root_ / "broken").string(), 1), NotFound);
  std::ofstream((root_ / "broken" / kPoseDatabaseFile).string()) << "not a database";
  EXPECT_THROW(load_generator((root_ / "broken").string(), 1), ParseError);
}

TEST_F(TrainedFilters, OutputSmoothingTrailsTheStateItDoesNotChange) {
  const std::string dir = (root_ / "m").string();
  const auto g = load_generator(dir, 1, false, true);
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = g->info().seed_trials.front();
  SessionState s = g->start(seed, 7, 1, StyleMode::kCurrent, OutputFormat::kFeatures);
  std::vector<std::vector<float>> out(1);
  g->step({&s}, out);
  EXPECT_EQ(out[0], s.current);  // the first frame starts the shown pose
  std::vector<float> shown = out[0];
  for (int t = 0; t < 5; ++t) {
    g->step({&s}, out);
    for (size_t d = 0; d < shown.size(); ++d) shown[d] += (1 - 0.5f) * (s.current[d] - shown[d]);
    EXPECT_EQ(out[0], shown);
  }
  // A state whose shown pose has the wrong size is refused by name.
  s.shown.resize(3);
  EXPECT_THROW(g->step({&s}, out), InvalidArgument);
}

// The manifest says where each foot point is planted (from the train trials as captured); a model
// that locks its feet without it is refused by name, and runs without its filters.
TEST_F(TrainedFilters, FootLockNeedsTheManifestsFootGround) {
  const std::string dir = (root_ / "m").string();
  const ModelSpec spec = read_model_spec(dir);
  ASSERT_TRUE(spec.foot_ground.has_value());
  EXPECT_EQ(spec.foot_ground->points[0].front(), "lFoot");
  EXPECT_EQ(spec.foot_ground->points[1].front(), "rFoot");
  for (int side = 0; side < 2; ++side)
    for (double h : spec.foot_ground->height[side]) EXPECT_TRUE(std::abs(h) < 50) << h;  // cm of a floor near 0
  // A locked channel output differs from the same model's with every other filter but without
  // the lock (frame by frame: the lock changes only the shown pose, so the states stay equal),
  // and stays finite.
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = spec.seeds.front().trial;
  fs::copy(dir, root_ / "unlocked", fs::copy_options::recursive);
  FilterConfig unlocked = spec.train.filters;
  unlocked.foot_lock_halflife = 0;
  export_model((root_ / "unlocked").string(), unlocked);
  const auto g = load_generator(dir, 1, false, true);
  const auto plain = load_generator((root_ / "unlocked").string(), 1, false, true);
  SessionState s = g->start(seed, 3, 1, StyleMode::kCurrent, OutputFormat::kChannels);
  SessionState p = plain->start(seed, 3, 1, StyleMode::kCurrent, OutputFormat::kChannels);
  std::vector<std::vector<float>> out(1), plain_out(1);
  double largest = 0;
  for (int t = 0; t < 60; ++t) {
    g->step({&s}, out);
    plain->step({&p}, plain_out);
    ASSERT_EQ(s.current, p.current) << t;
    for (size_t i = 0; i < out[0].size(); ++i)
      largest = std::max(largest, std::abs(static_cast<double>(out[0][i]) - plain_out[0][i]));
  }
  for (float v : out[0]) EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(s.feet.started);
  EXPECT_GT(largest, 0.1);  // BVH degrees or centimetres: the IK bent a leg
  RecordProperty("largest_channel_change_by_the_lock", std::to_string(largest));

  fs::copy(dir, root_ / "no_ground", fs::copy_options::recursive);
  nlohmann::json m = spec.manifest;
  m.erase("foot_ground");
  std::ofstream((root_ / "no_ground" / "manifest.json").string()) << m.dump();
  try {
    load_generator((root_ / "no_ground").string(), 1);
    FAIL() << "foot lock without foot_ground must be refused";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("foot_ground"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(load_generator((root_ / "no_ground").string(), 1, true, false));
}

TEST_F(TrainedFilters, ExportReplacesTheFilters) {
  const fs::path dir = root_ / "exported";
  fs::copy(root_ / "m", dir, fs::copy_options::recursive);
  FilterConfig off;
  export_model(dir.string(), off);
  const ModelSpec spec = read_model_spec(dir.string());
  EXPECT_FALSE(spec.train.filters.enabled());
  EXPECT_FALSE(spec.manifest.contains("pose_database"));
  // Off in the manifest equals switched off at load.
  EXPECT_EQ(roll(*load_generator(dir.string(), 1, false, true), 10),
            roll(*load_generator((root_ / "m").string(), 1, false, false), 10));
}

}  // namespace
}  // namespace motion
