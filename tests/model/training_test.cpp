// Tiny training runs on real data: the temporal loss falls for every variant and for the daz
// skeleton; same seed + one thread is bit-identical; resume (also after a stop request) equals an
// uninterrupted run.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/train/checkpoint.h"
#include "model/train/recovery_pool.h"
#include "model/train/train_config.h"
#include "model/train/trainer.h"
#include "tests/temp_path.h"
#include "tiny_config.h"

namespace motion {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path p = test::temp_path("model_training_" + name);
  fs::remove_all(p);
  return p;
}

// Mean training L_t of the first and the last progress window.
std::pair<double, double> first_and_last_loss(TrainConfig c, const fs::path& out) {
  Trainer trainer(c, Dataset::load(c.data));
  std::vector<double> losses;
  trainer.run(out.string(), [&](const nlohmann::json& e) {
    if (e.at("event") == "progress") losses.push_back(e.at("loss_t").get<double>());
  });
  if (losses.size() < 2) {  // fails the caller's comparisons instead of reading past the end
    ADD_FAILURE() << "only " << losses.size() << " progress reports";
    return {NAN, NAN};
  }
  return {losses.front(), losses.back()};
}

class VariantTraining : public ::testing::TestWithParam<const char*> {};

TEST_P(VariantTraining, CutsTemporalLoss) {
  TrainConfig c = testing::tiny_config();
  c.model.variant = parse_choice<Variant>(GetParam(), "variant");
  c.model.residual = false;  // start far from the target so the cut is unambiguous
  c.steps = 300;
  c.log_every = 30;
  auto [first, last] = first_and_last_loss(c, temp_dir(GetParam()));
  // Without style input the decoder must rebuild the pose from the noisy z alone, which a tiny
  // network learns slowly (docs/MODEL.md): a smaller but still clear cut is asserted.
  EXPECT_LT(last, (c.model.variant == Variant::kAdain ? 0.5 : 0.9) * first) << "first " << first << " last " << last;
}

INSTANTIATE_TEST_SUITE_P(Variants, VariantTraining, ::testing::Values("adain", "none", "gru", "lstm"));

// With a validation split, training's choices are made on it: validation measures its pairs, and
// the manifest says so; without one, the test split, as before.
TEST(Training, ValidatesOnTheValidationSplitWhenThereIsOne) {
  for (double fraction : {0.0, 0.2}) {
    TrainConfig c = testing::tiny_config();
    c.data.labels = {"walk", "run"};
    c.data.validation_fraction = fraction;
    c.steps = 1;
    const Dataset ds = Dataset::load(c.data);
    Trainer trainer(c, ds);
    const nlohmann::json v = trainer.validate();
    const char* split = fraction > 0 ? "validation" : "test";
    EXPECT_EQ(v.at("split"), split);
    EXPECT_EQ(v.at("test_pairs").get<size_t>(), ds.pairs(fraction > 0 ? ds.validation : ds.test).count());
    const fs::path out = temp_dir(std::string("validation_") + split);
    trainer.run(out.string(), nullptr);
    std::ifstream in(out / "manifest.json");
    const nlohmann::json m = nlohmann::json::parse(in);
    EXPECT_EQ(m.at("chosen_on"), split);
    EXPECT_EQ(m.at("split").at("validation_trials"), ds.validation_trials);
    EXPECT_EQ(m.at("config").at("data").at("validation_fraction"), fraction);
  }
}

TEST(Training, CutsTemporalLossOnDazSkeleton) {
  for (const char* rotation : {"euler", "6d"}) {
    TrainConfig c = testing::tiny_config("daz");
    c.data.rotation = rotation;
    c.model.residual = false;
    c.steps = 300;  // the 6d run needs more than 200 steps to halve its loss on the daz set of 87 trials
    c.log_every = 20;
    auto [first, last] = first_and_last_loss(c, temp_dir(std::string("daz_") + rotation));
    EXPECT_LT(last, 0.5 * first) << rotation << ": first " << first << " last " << last;
  }
}

TEST(Training, RolloutAndStyleDropoutTrain) {
  TrainConfig c = testing::tiny_config();
  c.model.residual = false;
  c.rollout = 3;
  c.style_dropout = 0.5;
  c.input_noise = 0.05;
  c.kl_warmup = 50;
  c.steps = 200;
  c.log_every = 20;
  auto [first, last] = first_and_last_loss(c, temp_dir("rollout"));
  EXPECT_LT(last, 0.6 * first) << "first " << first << " last " << last;
}

// Next poses of a few fixed sessions: a fingerprint of the weights.
std::vector<std::vector<float>> fingerprint(const fs::path& dir) {
  auto g = load_generator(dir.string(), 1);
  std::vector<SessionState> states;
  for (int i = 0; i < 3; ++i) {
    Seed s;
    states.push_back(g->start(s, 100 + i, 1.0f, StyleMode::kCurrent, OutputFormat::kFeatures));
  }
  std::vector<SessionState*> batch;
  for (auto& s : states) batch.push_back(&s);
  std::vector<std::vector<float>> out;
  for (int f = 0; f < 5; ++f) g->step(batch, out);
  return out;
}

TEST(Training, SameSeedIsBitIdentical) {
  TrainConfig c = testing::tiny_config();
  c.steps = 30;
  const Dataset data = Dataset::load(c.data);
  Trainer a(c, data), b(c, data);
  const fs::path dir_a = temp_dir("same_a"), dir_b = temp_dir("same_b");
  a.run(dir_a.string(), nullptr);
  b.run(dir_b.string(), nullptr);
  EXPECT_EQ(a.validate(), b.validate());
  EXPECT_EQ(fingerprint(dir_a), fingerprint(dir_b));
  TrainConfig other = c;
  other.seed = 2;
  Trainer d(other, data);
  d.run(temp_dir("same_c").string(), nullptr);
  EXPECT_NE(a.validate(), d.validate());
}

// With recovery the pool of rollout end states is trainer state too: it must survive the resume.
// Parameter: recovery.
class ResumeTraining : public ::testing::TestWithParam<double> {};

TEST_P(ResumeTraining, EqualsUninterruptedRun) {
  TrainConfig c = testing::tiny_config();
  c.steps = 40;
  c.rollout = 2;
  c.style_dropout = 0.5;
  c.input_noise = 0.05;
  c.recovery = GetParam();
  c.recovery_pool = 3 * c.batch;  // wraps round within the run
  const std::string name = "resume" + std::to_string(c.recovery);
  const fs::path whole = temp_dir(name + "whole"), part = temp_dir(name + "part"),
                 resumed = temp_dir(name + "resumed");
  const Dataset data = Dataset::load(c.data);
  Trainer(c, data).run(whole.string(), nullptr);
  TrainConfig half = c;
  half.steps = 20;
  Trainer(half, data).run(part.string(), nullptr);
  auto trainer = Trainer::resume(part.string(), [](TrainConfig& t) { t.steps = 40; });
  EXPECT_EQ(trainer->step(), 20);
  trainer->run(resumed.string(), nullptr);
  EXPECT_EQ(trainer->step(), 40);
  EXPECT_EQ(fingerprint(whole), fingerprint(resumed));
}

// A stop request (motion-train's SIGTERM) ends the run after the current step with a checkpoint
// that resumes to the uninterrupted run.
TEST(Training, StopRequestCheckpointsAndResumesExactly) {
  TrainConfig c = testing::tiny_config();
  c.steps = 30;
  const Dataset data = Dataset::load(c.data);
  const fs::path whole = temp_dir("stop_whole"), part = temp_dir("stop_part");
  Trainer(c, data).run(whole.string(), nullptr);
  std::atomic<bool> stop{false};
  Trainer stopped(c, data);
  int checkpoints = 0;
  EXPECT_FALSE(stopped.run(part.string(), [&](const nlohmann::json& e) {
    if (e.at("event") == "progress" && e.at("step") == 10) stop = true;
    if (e.at("event") == "checkpoint") ++checkpoints;
  }, &stop));
  EXPECT_EQ(stopped.step(), 10);
  EXPECT_EQ(checkpoints, 1);
  auto resumed = Trainer::resume(part.string());
  EXPECT_EQ(resumed->step(), 10);
  EXPECT_TRUE(resumed->run(part.string(), nullptr));
  EXPECT_EQ(fingerprint(whole), fingerprint(part));
}

INSTANTIATE_TEST_SUITE_P(TrainerState, ResumeTraining, ::testing::Values(0.0, 0.5));

// Recovery rows start from the model's own states and report how far those are from the data.
TEST(Training, RecoveryReportsItsPoolsDistanceAndBadSettingsAreRejected) {
  TrainConfig c = testing::tiny_config();
  c.rollout = 3;
  c.recovery = 0.5;
  c.steps = 4;
  Trainer trainer(c, Dataset::load(c.data));
  EXPECT_EQ(trainer.train_step().at("pool_distance").get<double>(), 0);  // empty pool: no such rows
  const double distance = trainer.train_step().at("pool_distance").get<double>();
  EXPECT_TRUE(std::isfinite(distance));
  EXPECT_GT(distance, 0);
  for (double bad : {-0.1, 1.0}) {
    c.recovery = bad;
    EXPECT_THROW(c.validate(), InvalidArgument) << bad;
  }
  c.recovery = 0.5;
  c.recovery_pool = 0;
  EXPECT_THROW(c.validate(), InvalidArgument);
}

// The message of the InvalidArgument that `f` must throw.
template <class F>
std::string invalid_argument_message(F&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted";
  return "";
}

// The message of reading `c`'s JSON with [train] `key` set to `value`, which must be refused.
std::string train_key_error(const TrainConfig& c, const std::string& key, const nlohmann::json& value) {
  nlohmann::json j = c;
  j["train"][key] = value;
  return invalid_argument_message([&] { j.get<TrainConfig>(); });
}

// Label-balanced and trial-balanced sampling (runs are 8% of the mb walk + run frames, the two
// long uneven-terrain walks 47% of the walk frames) train, each differently from uniform windows
// and from each other; an unknown mode is rejected by name.
TEST(Training, BalancedSamplingTrainsAndBadModesAreRejected) {
  TrainConfig c = testing::tiny_config();
  c.data.labels = {"walk", "run"};
  c.rollout = 2;
  c.steps = 10;
  const Dataset data = Dataset::load(c.data);
  std::vector<std::vector<std::vector<float>>> prints;
  for (Sampling mode : {Sampling::kFrames, Sampling::kLabels, Sampling::kTrials}) {
    c.sampling = mode;
    const fs::path out = temp_dir(std::string("sampling_") + choice_name(mode));
    Trainer trainer(c, data);
    trainer.run(out.string(), nullptr);
    EXPECT_EQ(read_model_spec(out.string()).train.sampling, mode);
    EXPECT_TRUE(std::isfinite(trainer.validate().at("val_t").get<double>())) << choice_name(mode);
    prints.push_back(fingerprint(out));
  }
  EXPECT_NE(prints[0], prints[1]);
  EXPECT_NE(prints[0], prints[2]);
  EXPECT_NE(prints[1], prints[2]);
  const std::string error = train_key_error(c, "sampling", "clips");
  EXPECT_NE(error.find("train.sampling 'clips' is not one of frames, labels, trials"), std::string::npos) << error;
}

// Recovery matched on the body alone (not the root's path) finds other clips, so trains
// differently; an unknown match is rejected by name.
// The second-difference term (train.w_second_diff) is what training cuts: from one seed, the
// rollout's mismatch of second differences to the real clip's ends lower with the term weighted
// than without it (logged either way).
TEST(Training, SecondDifferenceTermCutsTheRolloutsSecondDifferenceMismatch) {
  TrainConfig c = testing::tiny_config();
  c.rollout = 3;
  c.steps = 300;
  c.log_every = 30;
  const Dataset data = Dataset::load(c.data);
  std::vector<double> last;
  for (double w : {0.0, 100.0}) {
    c.w_second_diff = w;
    double tail = 0;
    int n = 0;
    Trainer(c, data).run(temp_dir("second_diff_" + std::to_string(int(w))).string(), [&](const nlohmann::json& e) {
      if (e.at("event") == "progress" && e.at("step").get<int>() > c.steps / 2)
        tail += e.at("loss_second_diff").get<double>(), ++n;
    });
    ASSERT_GT(n, 0);
    last.push_back(tail / n);
  }
  EXPECT_GT(last[0], 0);
  EXPECT_LT(last[1], 0.9 * last[0]) << "without " << last[0] << " with " << last[1];
}

TEST(Training, RecoveryMatchOnTheBodyTrainsDifferently) {
  TrainConfig c = testing::tiny_config();
  c.rollout = 3;
  c.recovery = 0.5;
  c.recovery_pool = 2 * c.batch;
  c.steps = 12;
  const Dataset data = Dataset::load(c.data);
  std::vector<std::vector<std::vector<float>>> prints;
  for (RecoveryMatch match : {RecoveryMatch::kAll, RecoveryMatch::kBody}) {
    c.recovery_match = match;
    const fs::path out = temp_dir(std::string("match_") + choice_name(match));
    Trainer(c, data).run(out.string(), nullptr);
    EXPECT_EQ(read_model_spec(out.string()).train.recovery_match, match);
    prints.push_back(fingerprint(out));
  }
  EXPECT_NE(prints[0], prints[1]);
  const std::string error = train_key_error(c, "recovery_match", "root");
  EXPECT_NE(error.find("recovery_match 'root' is not one of all, body"), std::string::npos) << error;
}

// "body" leaves exactly the root's path (heading change, displacement) out of the match, and
// constant features are never matched.
TEST(Training, RecoveryKeyOnTheBodyLeavesOutOnlyTheRootsPath) {
  const int D = 20;
  std::vector<bool> modelled(D, true);
  modelled[12] = false;
  EXPECT_EQ(recovery_key(modelled, RecoveryMatch::kAll), modelled);
  const std::vector<bool> body = recovery_key(modelled, RecoveryMatch::kBody);
  for (int f = 0; f < D; ++f) {
    const bool path = f >= FeatureLayout::kPathBegin && f < FeatureLayout::kPathBegin + FeatureLayout::kPathSize;
    EXPECT_EQ(body[f], modelled[f] && !path) << f;
  }
}

// A fine-tuning run starts from weights alone (a shipped model has no trainer state, so
// resume refuses it): the step count goes on, nothing trained gives back the same weights, the
// same stage twice gives the same result, and it trains.
TEST(Training, FineTuneStartsFromWeightsWithoutTrainerState) {
  TrainConfig c = testing::tiny_config();
  c.steps = 20;
  c.rollout = 2;
  c.recovery = 0.5;
  const fs::path part = temp_dir("tune_part"), same = temp_dir("tune_same"), a = temp_dir("tune_a"),
                 b = temp_dir("tune_b");
  Trainer(c, Dataset::load(c.data)).run(part.string(), nullptr);
  fs::remove(part / "trainer.pt");
  fs::remove(part / "trainer.json");
  EXPECT_THROW(Trainer::resume(part.string()), NotFound);
  auto untrained = Trainer::fine_tune(part.string());
  EXPECT_EQ(untrained->step(), 20);
  untrained->run(same.string(), nullptr);
  EXPECT_EQ(fingerprint(part), fingerprint(same));
  for (const fs::path& out : {a, b}) {
    auto stage = Trainer::fine_tune(part.string(), [](TrainConfig& t) { t.steps = 30; });
    stage->run(out.string(), nullptr);
    EXPECT_EQ(stage->step(), 30);
  }
  EXPECT_EQ(fingerprint(a), fingerprint(b));
  EXPECT_NE(fingerprint(part), fingerprint(a));
  EXPECT_THROW(Trainer::fine_tune(part.string(), [](TrainConfig& t) { t.seed = 7; }), InvalidArgument);
  // Data that are not the run's (here: a manifest whose normaliser was changed) are named.
  nlohmann::json manifest = read_model_spec(part.string()).manifest;
  manifest["normalizer"]["mean"][8] = manifest["normalizer"]["mean"][8].get<double>() + 1;
  std::ofstream(part / "manifest.json") << manifest.dump();
  const std::string error = invalid_argument_message([&] { Trainer::fine_tune(part.string()); });
  EXPECT_NE(error.find("not the ones this run was trained on"), std::string::npos) << error;
}

// A fine-tuning stage: a resumed run may change its [train] settings (here a longer rollout, the
// speed and acceleration losses and a lower learning rate) and then trains differently from the plain resume; it may
// not change the data, the model (but for root_path and root_height) or the seed.
TEST(Training, ResumeMayChangeTrainSettingsOnly) {
  TrainConfig c = testing::tiny_config();
  c.steps = 20;
  c.rollout = 2;
  const fs::path part = temp_dir("stage1"), plain = temp_dir("stage2_plain"), tuned = temp_dir("stage2_tuned");
  Trainer(c, Dataset::load(c.data)).run(part.string(), nullptr);
  auto same = Trainer::resume(part.string(), [](TrainConfig& t) { t.steps = 30; });
  same->run(plain.string(), nullptr);
  auto stage = Trainer::resume(part.string(), [](TrainConfig& t) {
    t.steps = 30;
    t.rollout = 4;
    t.w_speed = 1;
    t.lr_vae = 1e-4;
  });
  EXPECT_EQ(stage->step(), 20);
  stage->run(tuned.string(), nullptr);
  EXPECT_EQ(stage->step(), 30);
  const ModelSpec spec = read_model_spec(tuned.string());
  EXPECT_EQ(spec.train.rollout, 4);
  EXPECT_EQ(spec.train.w_speed, 1);
  EXPECT_GT(spec.manifest.at("training").at("losses").at("loss_speed").get<double>(), 0);
  EXPECT_NE(fingerprint(plain), fingerprint(tuned));
  const std::string refused = invalid_argument_message(
      [&] { Trainer::resume(part.string(), [](TrainConfig& t) { t.model.latent = 8; }); });
  EXPECT_NE(refused.find("keeps its data, model and seed (model.latent changed)"), std::string::npos) << refused;
  // The model settings a stage may switch: the weights keep their shapes.
  const fs::path switched = temp_dir("stage2_root_path");
  Trainer::resume(part.string(), [](TrainConfig& t) {
    t.model.root_path = RootMode::kOutput;
    t.model.root_height = RootMode::kOutput;
  })->run(switched.string(), nullptr);
  EXPECT_EQ(read_model_spec(switched.string()).train.model.root_path, RootMode::kOutput);
  EXPECT_EQ(read_model_spec(switched.string()).train.model.root_height, RootMode::kOutput);
  EXPECT_THROW(Trainer::resume(part.string(), [](TrainConfig& t) { t.data.rotation = "6d"; }), InvalidArgument);
  EXPECT_THROW(Trainer::resume(part.string(), [](TrainConfig& t) { t.batch = 0; }), InvalidArgument);
}

// Knobs deleted after they measured worse (docs/MODEL.md, "Removed knobs") are accepted at their
// old default, as old manifests and configs carry them, and refused by name at any other value.
TEST(Training, RemovedKnobsAreAcceptedOnlyAtTheirOldDefault) {
  const TrainConfig c = testing::tiny_config();
  nlohmann::json j = c;
  j["train"]["w_accel"] = 0.0;
  j["train"]["gan"] = "probability";
  j["train"]["recovery_ignore"] = nlohmann::json::array();
  j["train"]["w_window"] = 0.0;
  j["model"]["conditional"] = false;
  j["model"]["condition_size"] = 64;
  j["model"]["discriminator_input"] = "pose";
  EXPECT_EQ(nlohmann::json(j.get<TrainConfig>()), nlohmann::json(c));
  const std::string error = train_key_error(c, "w_accel", 30);
  EXPECT_NE(error.find("train.w_accel was removed"), std::string::npos) << error;
  const std::string window_error = train_key_error(c, "w_window", 0.5);
  EXPECT_NE(window_error.find("train.w_window was removed"), std::string::npos) << window_error;
  j["model"]["conditional"] = true;
  const std::string model_error = invalid_argument_message([&] { j.get<TrainConfig>(); });
  EXPECT_NE(model_error.find("model.conditional was removed"), std::string::npos) << model_error;
  EXPECT_NE(train_key_error(c, "w_acel", 0).find("unknown key 'train.w_acel'"), std::string::npos);
  nlohmann::json typo = c;
  typo["filters"]["smoothnig"] = 0.5;
  EXPECT_NE(invalid_argument_message([&] { typo.get<TrainConfig>(); }).find("unknown key 'filters.smoothnig'"),
            std::string::npos);
}

// The generator's step is the trainer's forward pass: one step from every test frame, without
// noise or joint limits, scores the trainer's validation loss (z = mu).
void expect_generator_matches_validation(TrainConfig c, const std::string& name) {
  c.steps = 60;
  c.rollout = 4;
  c.input_noise = 0.1;
  const fs::path dir = temp_dir(name);
  Trainer trainer(c, Dataset::load(c.data));
  trainer.run(dir.string(), nullptr);
  const double validation = trainer.validate().at("val_t_mean").get<double>();
  const ModelSpec spec = read_model_spec(dir.string());
  auto g = load_generator(dir.string(), 1, false);
  double sum = 0;
  int64_t terms = 0;
  for (const SeedClip& seed_clip : spec.seeds) {
    std::vector<SessionState> states;
    for (int t = 1; t + 1 < seed_clip.clip.frames; ++t) {
      Seed s;
      s.kind = Seed::Kind::kDataset;
      s.trial = seed_clip.trial;
      s.frame = t;
      states.push_back(g->start(s, 1, 0.0f, g->info().default_style, OutputFormat::kFeatures));
    }
    std::vector<SessionState*> batch;
    for (auto& s : states) batch.push_back(&s);
    std::vector<std::vector<float>> out;
    g->step(batch, out);
    for (size_t i = 0; i < out.size(); ++i) {
      std::vector<float> real(seed_clip.clip.frame(static_cast<int>(i) + 2),
                              seed_clip.clip.frame(static_cast<int>(i) + 2) + spec.layout.dim());
      spec.normalizer.normalize(real);
      for (int d = 0; d < spec.layout.dim(); ++d) {
        if (spec.normalizer.constant[d]) continue;
        sum += (out[i][d] - real[d]) * (out[i][d] - real[d]);
        ++terms;
      }
    }
  }
  ASSERT_GT(terms, 0);
  EXPECT_NEAR(sum / terms, validation, 0.05 * validation);
}

TEST(Training, GeneratorStepMatchesTheTrainersValidation) {
  expect_generator_matches_validation(testing::tiny_config(), "generator_step");
}

// The shipped model's options (docs/MODEL.md) train, save, load and generate too.
TEST(Training, ShippedOptionsMatchTheirValidation) {
  TrainConfig c = testing::tiny_config();
  c.model.style_bound = 3;
  c.model.root_path = RootMode::kOutput;
  c.model.root_height = RootMode::kOutput;
  c.input_noise_mode = NoiseMode::kShared;
  c.sampling = Sampling::kTrials;
  c.recovery = 0.5;
  c.recovery_match = RecoveryMatch::kBody;
  c.w_speed = 10;
  expect_generator_matches_validation(c, "generator_step_shipped_options");
}

// 6-D rotation features (docs/MODEL.md, "Pose as a signal over joints") take the same path end
// to end.
TEST(Training, SixDRotationFeaturesMatchTheirValidation) {
  TrainConfig c = testing::tiny_config();
  c.data.rotation = "6d";
  expect_generator_matches_validation(c, "generator_step_6d");
}

// Model v3's options: the transition posterior (inference reads the prior, as validation's mean
// does) and the decoder reading the state.
TEST(Training, TransitionPosteriorWithDecoderStateMatchesItsValidation) {
  TrainConfig c = testing::tiny_config();
  c.model.posterior = Posterior::kTransition;
  c.model.decoder_state = true;
  expect_generator_matches_validation(c, "generator_step_transition_state");
}

}  // namespace
}  // namespace motion
