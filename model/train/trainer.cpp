#include "model/train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <torch/torch.h>

#include "model/data/control.h"
#include "model/data/error.h"
#include "model/net/motion_vae.h"
#include "model/train/checkpoint.h"
#include "model/train/losses.h"
#include "model/train/pose_database.h"
#include "model/train/recovery_pool.h"
#include "model/runtime/native_weights.h"

namespace motion {

namespace fs = std::filesystem;

// Normalised frames of a split in one tensor, with the start frames of every training window.
struct Frames {
  torch::Tensor x;               // (N, D)
  torch::Tensor control;         // (N, ControlStats::size()) normalised, model.control only
  std::vector<int64_t> starts;   // frame t of each window: needs t+rollout inside the clip
  std::vector<int64_t> previous; // index of x_t-1 for each start (x_t itself at a clip's start)
  std::vector<std::pair<int64_t, int64_t>> clip;  // each start's clip, [first, end) frames of x
  std::vector<std::vector<size_t>> by_label;  // indices into starts, one list per label
  // The same per label and source trial (its mirrored copy and resampling phases together).
  std::vector<std::vector<std::vector<size_t>>> by_trial;
};

static Frames make_frames(const std::vector<FeatureClip>& clips, const Dataset& dataset, int rollout,
                          const ControlStats* control) {
  Frames f;
  std::vector<float> all, controls;
  int64_t offset = 0;
  std::map<std::string, size_t> label_slot;
  std::vector<std::map<std::string, size_t>> trial_slot;
  for (const FeatureClip& clip : clips) {
    const size_t slot = label_slot.emplace(clip.label, label_slot.size()).first->second;
    if (slot == f.by_label.size()) {
      f.by_label.emplace_back();
      f.by_trial.emplace_back();
      trial_slot.emplace_back();
    }
    const size_t trial = trial_slot[slot].emplace(clip.trial, trial_slot[slot].size()).first->second;
    if (trial == f.by_trial[slot].size()) f.by_trial[slot].emplace_back();
    std::vector<float> v(clip.values);
    dataset.normalizer.normalize(v);
    all.insert(all.end(), v.begin(), v.end());
    if (control) {
      const std::vector<float> c = normalized_controls(clip, dataset, *control);
      controls.insert(controls.end(), c.begin(), c.end());
    }
    for (int t = 0; t + rollout < clip.frames; ++t) {
      f.by_label[slot].push_back(f.starts.size());
      f.by_trial[slot][trial].push_back(f.starts.size());
      f.starts.push_back(offset + t);
      f.previous.push_back(offset + (t > 0 ? t - 1 : 0));
      f.clip.emplace_back(offset, offset + clip.frames);
    }
    offset += clip.frames;
  }
  // A label or trial whose clips are all shorter than the rollout has no windows to sample.
  auto drop_empty = [](auto& lists) {
    lists.erase(std::remove_if(lists.begin(), lists.end(), [](const auto& w) { return w.empty(); }),
                lists.end());
  };
  for (auto& trials : f.by_trial) drop_empty(trials);
  drop_empty(f.by_label);
  drop_empty(f.by_trial);
  const int64_t D = clips.empty() ? 0 : clips.front().dim;
  f.x = torch::from_blob(all.data(), {offset, D}).clone();
  if (control) f.control = torch::from_blob(controls.data(), {offset, control->size()}).clone();
  return f;
}

// A loaded Adam state carries the options it was saved with; a resumed stage sets its own.
static void set_options(torch::optim::Adam& optimizer, double lr, double weight_decay = 0) {
  for (auto& group : optimizer.param_groups())
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr).weight_decay(weight_decay);
}

// The VAE's learning rate at `step`: lr_vae, or a cosine from lr_vae to lr_vae_final over `steps`.
static double vae_learning_rate(const TrainConfig& c, int step) {
  if (c.lr_vae_final <= 0 || c.steps <= 0) return c.lr_vae;
  const double progress = std::min(1.0, double(step) / c.steps);
  return c.lr_vae_final + 0.5 * (c.lr_vae - c.lr_vae_final) * (1 + std::cos(M_PI * progress));
}

// One batch of training windows: row b starts at frame start[b] of train.x, x_t-1 at previous[b].
// The first `pooled.cur.size(0)` rows start from states of the model's own instead (recovery),
// and their windows are the real clips nearest to those states.
struct Batch {
  std::vector<int64_t> start, previous;
  std::vector<std::pair<int64_t, int64_t>> clip;  // of each row's window (Frames::clip)
  PooledStates pooled;
  int recovery_rows() const { return pooled.cur.defined() ? static_cast<int>(pooled.cur.size(0)) : 0; }
};

// What a rollout of a batch produced: the VAE's loss terms summed over its steps, each step's
// generated and real x_t+k+1 for the discriminator, and its end state for the recovery pool.
struct Rollout {
  torch::Tensor loss_t = torch::zeros({}), loss_kl = torch::zeros({}),
                loss_adv = torch::zeros({}), loss_speed = torch::zeros({}),
                loss_second_diff = torch::zeros({});
  std::vector<torch::Tensor> generated, real;
  torch::Tensor end_cur, end_prev;  // the last prediction and the clean pose it was made from
};

struct Trainer::Impl {
  TrainConfig config;
  Dataset dataset;
  PoseShape shape;
  MotionVae vae{nullptr};
  Discriminator disc{nullptr};
  std::unique_ptr<torch::optim::Adam> vae_opt, disc_opt;
  at::Generator gen;             // all of training's torch randomness
  std::mt19937_64 sampler;       // batch sampling
  std::optional<ControlStats> control;  // model.control: the training data's (control.h)
  Frames train;
  std::optional<RecoveryPool> pool;  // only with train.recovery > 0
  int step = 0;
  double seconds = 0;            // training time so far (across resumes)
  nlohmann::json last_validation, last_losses;
  std::string pose_database;     // the projector's file, built at the first checkpoint that needs it
  nlohmann::json pose_database_record;  // its manifest entry
  std::optional<nlohmann::json> foot_ground;  // the manifest's foot_ground entry, found at the first checkpoint

  Impl(const TrainConfig& c, Dataset d) : config(c), dataset(std::move(d)) {
    config.validate();
    if (dataset.train.empty() || dataset.test.empty())
      throw InvalidArgument("training needs clips in both splits (train " +
                            std::to_string(dataset.train.size()) + ", test " +
                            std::to_string(dataset.test.size()) + ")");
    at::set_num_threads(config.threads);
    torch::manual_seed(config.seed);
    gen = at::detail::createCPUGenerator(config.seed);
    sampler.seed(config.seed);
    shape = PoseShape::make(dataset.layout.joint_of, dataset.normalizer.constant);
    vae = MotionVae(config.model, shape);
    disc = Discriminator(config.model, shape.dim);
    vae_opt = std::make_unique<torch::optim::Adam>(
        vae->parameters(),
        torch::optim::AdamOptions(config.lr_vae).weight_decay(config.weight_decay));
    disc_opt = std::make_unique<torch::optim::Adam>(disc->parameters(),
                                                    torch::optim::AdamOptions(config.lr_disc));
    if (config.model.control) control = fit_control_stats(dataset, config.model.motion_styles);
    train = make_frames(dataset.train, dataset, config.rollout, control ? &*control : nullptr);
    if (train.starts.empty())
      throw InvalidArgument("no training clip is longer than rollout + 1 = " +
                            std::to_string(config.rollout + 1) + " frames");
    if (config.recovery > 0)
      pool.emplace(config.recovery_pool, recovery_key(shape.modelled, config.recovery_match),
                   train.x.index_select(0, torch::tensor(train.starts, torch::kLong)),
                   train.x.index_select(0, torch::tensor(train.previous, torch::kLong)));
  }

  torch::Tensor inference_style(const torch::Tensor& cur) const {
    return config.style_mode == InferenceStyle::kOnes ? torch::ones_like(cur) : cur;
  }

  template <class T>
  const T& pick_one(const std::vector<T>& items) {
    return items[std::uniform_int_distribution<size_t>(0, items.size() - 1)(sampler)];
  }

  // An index into train.starts, drawn as config.sampling says.
  size_t pick_start() {
    switch (config.sampling) {
      case Sampling::kLabels: return pick_one(pick_one(train.by_label));
      case Sampling::kTrials: return pick_one(pick_one(pick_one(train.by_trial)));
      case Sampling::kFrames: break;
    }
    return std::uniform_int_distribution<size_t>(0, train.starts.size() - 1)(sampler);
  }

  Batch sample_batch() {
    Batch batch;
    for (int b = 0; b < config.batch; ++b) {
      const size_t i = pick_start();
      batch.start.push_back(train.starts[i]);
      batch.previous.push_back(train.previous[i]);
      batch.clip.push_back(train.clip[i]);
    }
    return batch;
  }

  // Once the pool holds a batch, its first round(recovery x batch) rows restart from pooled
  // states and are taught the real clip nearest to each.
  void restart_from_pool(Batch& batch) {
    if (!pool || pool->size() < config.batch) return;
    const int rows = static_cast<int>(std::lround(config.batch * config.recovery));
    if (rows == 0) return;
    batch.pooled = pool->draw(rows, sampler);
    for (int r = 0; r < rows; ++r) {
      batch.start[r] = train.starts[batch.pooled.nearest[r]];
      batch.previous[r] = train.previous[batch.pooled.nearest[r]];
      batch.clip[r] = train.clip[batch.pooled.nearest[r]];
    }
  }

  // x_t and x_t-1 as the model reads them at the first step: the clean poses plus input noise.
  std::pair<torch::Tensor, torch::Tensor> add_input_noise(const torch::Tensor& cur,
                                                          const torch::Tensor& prev) {
    if (config.input_noise <= 0) return {cur, prev};
    const auto mask = vae->packer.mask();
    auto noise = config.input_noise * torch::randn(cur.sizes(), gen) * mask;
    auto prev_noise = config.input_noise_mode == NoiseMode::kShared
                          ? noise
                          : config.input_noise * torch::randn(prev.sizes(), gen) * mask;
    return {cur + noise, prev + prev_noise};
  }

  // The batch's windows, config.rollout steps, each step reading the previous prediction; every
  // step is scored against the real next frame of the window.
  Rollout roll_out(const Batch& batch) {
    const int B = config.batch, K = config.rollout, R = batch.recovery_rows();
    const auto index = torch::tensor(batch.start, torch::kLong);
    // The real x_t and x_t-1 the targets continue, and the clean ones the model starts from (the
    // same but for pooled rows); the model reads them with input noise, the losses without.
    const auto clip_cur = train.x.index_select(0, index);
    const auto clip_prev = train.x.index_select(0, torch::tensor(batch.previous, torch::kLong));
    auto clean_cur = clip_cur, clean_prev = clip_prev;
    if (R > 0) {
      clean_cur = torch::cat({batch.pooled.cur, clip_cur.narrow(0, R, B - R)});
      clean_prev = torch::cat({batch.pooled.prev, clip_prev.narrow(0, R, B - R)});
    }
    auto [cur, prev] = add_input_noise(clean_cur, clean_prev);
    const auto mask = vae->packer.mask();
    Rollout r;
    torch::Tensor hidden;
    auto real = clip_cur, from = clean_cur;
    for (int k = 0; k < K; ++k) {
      auto target = train.x.index_select(0, index + (k + 1));
      auto style = target;
      if (config.style_dropout > 0) {
        auto drop = torch::rand({B, 1}, gen) < config.style_dropout;
        style = torch::where(drop, inference_style(cur), target);
      }
      auto eps = torch::randn({B, config.model.latent}, gen);
      // The control at the frame stepped from: the real root's next second from there.
      if (control) eps = torch::cat({eps, train.control.index_select(0, index + k)}, 1);
      auto out = vae->forward(cur, prev, style, eps, hidden, target);
      r.loss_t = r.loss_t + temporal_loss(out.next, target, mask);
      r.loss_kl = r.loss_kl + (out.q_mu.defined()
                                   ? kl_loss(out.q_mu, out.q_logvar, out.mu, out.logvar, config.free_bits)
                                   : kl_loss(out.mu, out.logvar, config.free_bits));
      // At k = 0 the input carries input noise; the change the model made is from the clean pose.
      if (k > 0) from = cur;
      if (config.w_d > 0) r.loss_adv = r.loss_adv + adversarial_loss(disc->forward(out.next));
      if (config.w_speed > 0)
        r.loss_speed = r.loss_speed + speed_loss(vae->packer.rms(out.next - from),
                                                 vae->packer.rms(target - real));
      r.generated.push_back(out.next);
      r.real.push_back(target);
      real = target;
      prev = cur;
      cur = out.next;
      hidden = out.hidden;
    }
    {
      // Each sequence from its own start: the clean x_t-1, x_t, then the K steps (only logged
      // without its weight).
      std::optional<torch::NoGradGuard> logged_only;
      if (config.w_second_diff <= 0) logged_only.emplace();
      std::vector<torch::Tensor> g = {clean_prev, clean_cur}, t = {clip_prev, clip_cur};
      g.insert(g.end(), r.generated.begin(), r.generated.end());
      t.insert(t.end(), r.real.begin(), r.real.end());
      for (int k = 1; k <= K; ++k)
        r.loss_second_diff = r.loss_second_diff + temporal_loss(g[k + 1] - 2 * g[k] + g[k - 1],
                                                                t[k + 1] - 2 * t[k] + t[k - 1], mask);
    }
    r.end_cur = cur.detach();
    r.end_prev = from.detach();
    return r;
  }

  // Until the pool is full every row's end state enters it; then, chained, only the pooled
  // rows', so over steps the pool holds the states of ever longer generations.
  void refill_pool(const Rollout& r, const Batch& batch) {
    if (!pool) return;
    const int R = batch.recovery_rows();
    const int64_t n = config.recovery_chain && R > 0 && pool->full() ? R : config.batch;
    pool->add(r.end_cur.narrow(0, 0, n), r.end_prev.narrow(0, 0, n));
  }

  void optimise(torch::optim::Adam& optimizer, const torch::Tensor& loss,
                const std::vector<torch::Tensor>& parameters) {
    optimizer.zero_grad();
    loss.backward();
    if (config.clip_grad > 0) torch::nn::utils::clip_grad_norm_(parameters, config.clip_grad);
    optimizer.step();
  }

  // Eq. 8, the joint-speed and second-difference terms, averaged over the rollout's steps, then
  // one VAE step and one discriminator step on the rollout's real and (detached) generated poses.
  nlohmann::json optimise_losses(Rollout& r) {
    const int K = config.rollout;
    const auto loss_t = r.loss_t / K, loss_kl = r.loss_kl / K, loss_adv = r.loss_adv / K,
               loss_speed = r.loss_speed / K, loss_second_diff = r.loss_second_diff / K;
    const double warm = config.kl_warmup > 0 ? std::min(1.0, double(step) / config.kl_warmup) : 1.0;
    const auto loss = config.w_t * loss_t + warm * config.w_kl * loss_kl +
                      config.w_d * loss_adv + config.w_speed * loss_speed +
                      config.w_second_diff * loss_second_diff;
    optimise(*vae_opt, loss, vae->parameters());
    const auto d_loss = discriminator_loss(disc->forward(torch::cat(r.real)),
                                           disc->forward(torch::cat(r.generated).detach()));
    optimise(*disc_opt, d_loss, disc->parameters());
    nlohmann::json losses = {{"loss_t", loss_t.item<double>()}, {"loss_kl", loss_kl.item<double>()},
                             {"loss_adv", loss_adv.item<double>()}, {"loss_d", d_loss.item<double>()},
                             {"loss_speed", loss_speed.item<double>()},
                             {"loss_second_diff", loss_second_diff.item<double>()}};
    return losses;
  }

  nlohmann::json train_step() {
    if (config.lr_vae_final > 0) set_options(*vae_opt, vae_learning_rate(config, step), config.weight_decay);
    Batch batch = sample_batch();
    restart_from_pool(batch);
    Rollout rollout = roll_out(batch);
    refill_pool(rollout, batch);
    nlohmann::json losses = optimise_losses(rollout);
    ++step;
    // How far the pooled states are from the data (per-feature squared distance): the drift.
    if (pool) losses["pool_distance"] = batch.pooled.distance;
    if (config.lr_vae_final > 0) losses["lr_vae"] = vae_learning_rate(config, step);
    return losses;
  }

  nlohmann::json validate(std::string split) {
    torch::NoGradGuard no_grad;
    // Choices during training (checkpoints, stopping) are made on validation when the run has one.
    if (split.empty()) split = dataset.validation.empty() ? "test" : "validation";
    if (split != "validation" && split != "test" && split != "train")
      throw InvalidArgument("validate: split must be validation, test or train, got '" + split + "'");
    if (split == "validation" && dataset.validation.empty())
      throw InvalidArgument("validate: this run has no validation split");
    const std::vector<FeatureClip>& clips = split == "validation" ? dataset.validation
                                            : split == "train"      ? dataset.train
                                                                    : dataset.test;
    const Dataset::Pairs pairs = dataset.pairs(clips);
    const int64_t N = static_cast<int64_t>(pairs.count()), D = pairs.dim;
    auto as_tensor = [&](const std::vector<float>& v) {
      return torch::from_blob(const_cast<float*>(v.data()), {N, D}).clone();
    };
    auto prev = as_tensor(pairs.prev), cur = as_tensor(pairs.cur), next = as_tensor(pairs.next);
    // model.control: each pair's control, the real root's next second from x_t (as in training).
    torch::Tensor controls;
    if (control) {
      std::vector<float> v;
      for (const FeatureClip& clip : clips) {
        const std::vector<float> c = normalized_controls(clip, dataset, *control);
        v.insert(v.end(), c.begin(), c.begin() + std::max(0, clip.frames - 1) * control->size());
      }
      controls = torch::from_blob(v.data(), {N, control->size()}).clone();
    }
    const auto mask = vae->packer.mask();
    at::Generator fixed = at::detail::createCPUGenerator(12345);
    double sampled = 0, mean = 0;
    vae->eval();
    for (int64_t i = 0; i < N; i += 2048) {
      const int64_t n = std::min<int64_t>(2048, N - i);
      auto c = cur.narrow(0, i, n), p = prev.narrow(0, i, n), x = next.narrow(0, i, n);
      // z's noise drawn from its prior (sampled) or at its mean, then the control.
      const auto drawn = torch::randn({n, config.model.latent}, fixed);
      auto inputs = [&](const torch::Tensor& noise) {
        return control ? torch::cat({noise, controls.narrow(0, i, n)}, 1) : noise;
      };
      sampled += temporal_loss(vae->forward(c, p, inference_style(c), inputs(drawn)).next, x, mask).item<double>() * n;
      mean += temporal_loss(vae->forward(c, p, inference_style(c), inputs(torch::zeros_like(drawn))).next, x, mask)
                  .item<double>() * n;
    }
    vae->train();
    const double copy = temporal_loss(cur, next, mask).item<double>();
    const double velocity = temporal_loss(2 * cur - prev, next, mask).item<double>();
    last_validation = {{"step", step},       {"val_t", sampled / N},       {"val_t_mean", mean / N},
                       {"copy_t", copy},     {"velocity_t", velocity},     {"test_pairs", N},
                       {"split", split}};
    return last_validation;
  }

  void save(const std::string& dir) {
    nlohmann::json manifest = make_manifest(config, dataset);
    if (control) manifest["control"] = *control;  // fitted once, at the start
    manifest["training"] = {{"step", step},           {"seconds", seconds},
                            {"threads", config.threads}, {"losses", last_losses},
                            {"validation", last_validation},
                            {"macs_per_frame", vae->macs_per_frame()}};
    std::ostringstream rng;
    rng << sampler;
    const std::string native = native_weights_bytes(*vae);
    record_native_weights(manifest, native);
    if (config.filters.projection > 0 && pose_database.empty()) {
      const PoseDatabase db = build_pose_database(dataset, config.filters);
      pose_database = pose_database_bytes(db);
      pose_database_record = pose_database_entry(pose_database, db);
    }
    if (!pose_database.empty()) manifest["pose_database"] = pose_database_record;
    if (!foot_ground) foot_ground = foot_ground_entry(dataset);
    if (!foot_ground->is_null()) manifest["foot_ground"] = *foot_ground;
    write_checkpoint(dir, manifest, [&](const std::string& tmp) {
      if (!pose_database.empty()) {
        std::ofstream db_out(fs::path(tmp) / kPoseDatabaseFile, std::ios::binary);
        db_out << pose_database;
        if (!db_out.flush()) throw std::runtime_error("cannot write " + tmp + "/" + kPoseDatabaseFile);
      }
      std::ofstream native_out(fs::path(tmp) / kNativeWeightsFile, std::ios::binary);
      native_out << native;
      if (!native_out.flush()) throw std::runtime_error("cannot write " + tmp + "/" + kNativeWeightsFile);
      torch::serialize::OutputArchive weights;
      add_module(weights, *vae, "vae");
      add_module(weights, *disc, "disc");
      weights.save_to((fs::path(tmp) / "weights.pt").string());
      torch::serialize::OutputArchive state, vae_state, disc_state;
      vae_opt->save(vae_state);
      disc_opt->save(disc_state);
      state.write("vae_opt", vae_state);
      state.write("disc_opt", disc_state);
      state.write("generator", gen.get_state());
      if (pool) {
        state.write("pool_cur", pool->cur());
        state.write("pool_prev", pool->prev());
      }
      state.save_to((fs::path(tmp) / "trainer.pt").string());
      std::ofstream(fs::path(tmp) / "trainer.json")
          << nlohmann::json{{"step", step},          {"seconds", seconds}, {"sampler", rng.str()},
                            {"pool_size", pool ? pool->size() : 0}, {"pool_next", pool ? pool->next() : 0}}
                 .dump();
    });
  }
};

Trainer::Trainer(const TrainConfig& config, Dataset dataset)
    : impl_(std::make_unique<Impl>(config, std::move(dataset))) {}
Trainer::Trainer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Trainer::~Trainer() = default;

std::unique_ptr<Trainer::Impl> Trainer::load_run(const std::string& dir,
                                                const std::function<void(TrainConfig&)>& adjust) {
  ModelSpec spec = read_model_spec(dir);
  if (adjust) {
    const TrainConfig saved = spec.train;
    adjust(spec.train);
    // The weights and the normaliser belong to the run-scope knobs (data_root, root_path and
    // root_height are not: where the data are, and what the same weights read).
    std::vector<std::string> changed;
    for (const Knob<TrainConfig>& k : all_train_config_knobs())
      if (k.scope == KnobScope::kRun && k.get(spec.train) != k.get(saved))
        changed.push_back(k.section + "." + k.name);
    if (!changed.empty())
      throw InvalidArgument(fmt::format("{}: a resumed run keeps its data, model and seed ({} changed)",
                                        dir, fmt::join(changed, ", ")));
    spec.train.validate();
  }
  auto impl = std::make_unique<Impl>(spec.train, Dataset::load(spec.train.data));
  const Normalizer& now = impl->dataset.normalizer;
  if (now.mean.size() != spec.normalizer.mean.size())
    throw InvalidArgument(fmt::format("{}: the training data in {} have {} features, the run {}", dir,
                                      spec.train.data.data_root, now.mean.size(), spec.normalizer.mean.size()));
  for (size_t d = 0; d < now.mean.size(); ++d)
    if (std::abs(now.mean[d] - spec.normalizer.mean[d]) > 1e-5f * (1 + std::abs(now.mean[d])) ||
        std::abs(now.std[d] - spec.normalizer.std[d]) > 1e-5f * (1 + now.std[d]))
      throw InvalidArgument(fmt::format(
          "{}: the training data in {} are not the ones this run was trained on (channel {} has "
          "mean {} std {} there, {} {} in the manifest)",
          dir, spec.train.data.data_root, spec.layout.names[d], now.mean[d], now.std[d],
          spec.normalizer.mean[d], spec.normalizer.std[d]));
  load_module((fs::path(dir) / "weights.pt").string(), *impl->vae, "vae");
  load_module((fs::path(dir) / "weights.pt").string(), *impl->disc, "disc");
  if (spec.manifest.contains("training")) {
    const auto& training = spec.manifest["training"];
    impl->step = training.value("step", 0);
    impl->seconds = training.value("seconds", 0.0);
    impl->last_losses = training.value("losses", nlohmann::json());
    impl->last_validation = training.value("validation", nlohmann::json());
  }
  return impl;
}

std::unique_ptr<Trainer> Trainer::fine_tune(const std::string& dir,
                                            const std::function<void(TrainConfig&)>& adjust) {
  auto impl = load_run(dir, adjust);
  // Fresh randomness too, but not the stream the run started with at step 0.
  const uint64_t seed = impl->config.seed + static_cast<uint64_t>(impl->step);
  impl->gen = at::detail::createCPUGenerator(seed);
  impl->sampler.seed(seed);
  return std::unique_ptr<Trainer>(new Trainer(std::move(impl)));
}

std::unique_ptr<Trainer> Trainer::resume(const std::string& dir,
                                         const std::function<void(TrainConfig&)>& adjust) {
  const fs::path state_json = fs::path(dir) / "trainer.json";
  std::ifstream in(state_json);
  if (!in) throw NotFound(state_json.string() + ": missing (the checkpoint has no trainer state)");
  nlohmann::json state;
  try {
    state = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(state_json.string() + ": " + e.what());
  }
  auto impl = load_run(dir, adjust);
  torch::serialize::InputArchive archive, vae_state, disc_state;
  const std::string trainer_pt = (fs::path(dir) / "trainer.pt").string();
  if (!fs::exists(trainer_pt)) throw NotFound(trainer_pt + ": missing");
  try {
    archive.load_from(trainer_pt);
    archive.read("vae_opt", vae_state);
    archive.read("disc_opt", disc_state);
    impl->vae_opt->load(vae_state);
    impl->disc_opt->load(disc_state);
    set_options(*impl->vae_opt, vae_learning_rate(impl->config, impl->step), impl->config.weight_decay);
    set_options(*impl->disc_opt, impl->config.lr_disc);
    torch::Tensor generator;
    archive.read("generator", generator);
    impl->gen.set_state(generator);
    // A run saved without recovery (or with another pool size) starts with an empty pool.
    torch::Tensor pool_cur, pool_prev;
    if (impl->pool && archive.try_read("pool_cur", pool_cur) && archive.try_read("pool_prev", pool_prev))
      impl->pool->restore(pool_cur, pool_prev, state.value("pool_size", int64_t{0}),
                          state.value("pool_next", int64_t{0}));
  } catch (const c10::Error& e) {
    throw ParseError(trainer_pt + ": " + std::string(e.what_without_backtrace()).substr(0, 200));
  }
  impl->step = state.at("step").get<int>();
  impl->seconds = state.at("seconds").get<double>();
  std::istringstream rng(state.at("sampler").get<std::string>());
  rng >> impl->sampler;
  return std::unique_ptr<Trainer>(new Trainer(std::move(impl)));
}

const TrainConfig& Trainer::config() const { return impl_->config; }
int Trainer::step() const { return impl_->step; }
nlohmann::json Trainer::train_step() { return impl_->train_step(); }
nlohmann::json Trainer::validate(const std::string& split) { return impl_->validate(split); }
void Trainer::save(const std::string& dir) { impl_->save(dir); }

bool Trainer::run(const std::string& out_dir, const ProgressFn& progress,
                  const std::atomic<bool>* stop) {
  Impl& m = *impl_;
  at::set_num_threads(m.config.threads);
  const int total = m.config.steps;
  const int first = m.step;
  nlohmann::json sums = nlohmann::json::object();
  int in_window = 0;
  auto window_start = std::chrono::steady_clock::now();
  const auto run_start = window_start;
  while (m.step < total) {
    const auto t0 = std::chrono::steady_clock::now();
    const nlohmann::json losses = m.train_step();
    m.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (auto it = losses.begin(); it != losses.end(); ++it)
      sums[it.key()] = sums.value(it.key(), 0.0) + it->get<double>();
    ++in_window;
    const bool last = m.step == total;
    if (m.step % m.config.log_every == 0 || last) {
      const auto now = std::chrono::steady_clock::now();
      const double window = std::chrono::duration<double>(now - window_start).count();
      const double elapsed = std::chrono::duration<double>(now - run_start).count();
      nlohmann::json event = {{"event", "progress"}, {"step", m.step}, {"steps", total}};
      for (auto it = sums.begin(); it != sums.end(); ++it)
        event[it.key()] = it->get<double>() / in_window;
      m.last_losses = event;
      m.last_losses.erase("event");
      event["pairs_per_s"] = in_window * double(m.config.batch) * m.config.rollout / window;
      event["eta_s"] = elapsed / (m.step - first) * (total - m.step);
      if (progress) progress(event);
      sums = nlohmann::json::object();
      in_window = 0;
      window_start = now;
    }
    if ((m.config.val_every > 0 && m.step % m.config.val_every == 0) || last) {
      nlohmann::json event = m.validate("");
      event["event"] = "validation";
      if (progress) progress(event);
    }
    const bool stopping = !last && stop && stop->load();
    if ((m.config.checkpoint_every > 0 && m.step % m.config.checkpoint_every == 0) || last ||
        stopping) {
      m.save(out_dir);
      if (progress) progress({{"event", "checkpoint"}, {"step", m.step}, {"dir", out_dir}});
    }
    if (stopping) return false;
  }
  if (first == total) {  // nothing to train (e.g. resumed at the end): still write the checkpoint
    m.validate("");
    m.save(out_dir);
  }
  return true;
}

// Writes `text` to `path` through a temporary sibling renamed into place.
static void replace_file(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out.flush()) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, path);
}

void export_model(const std::string& dir, const std::optional<FilterConfig>& filters,
                  const std::string& data_root) {
  ModelSpec spec = read_model_spec(dir);
  MotionVae vae(spec.train.model, PoseShape::make(spec.layout.joint_of, spec.normalizer.constant));
  load_module((fs::path(dir) / "weights.pt").string(), *vae, "vae");
  if (filters) {
    filters->validate();
    spec.manifest["config"]["filters"] = *filters;
    spec.manifest.erase("pose_database");
    fs::remove(fs::path(dir) / kPoseDatabaseFile);
    DatasetConfig data = spec.train.data;
    if (!data_root.empty()) data.data_root = data_root;
    Dataset dataset = Dataset::load(data);
    dataset.normalizer = spec.normalizer;  // the model's, whatever the data hold now
    spec.manifest.erase("foot_ground");
    if (const nlohmann::json ground = foot_ground_entry(dataset); !ground.is_null()) spec.manifest["foot_ground"] = ground;
    if (spec.train.model.control) spec.manifest["control"] = fit_control_stats(dataset, spec.train.model.motion_styles);
    if (filters->projection > 0) {
      const PoseDatabase db = build_pose_database(dataset, *filters);
      const std::string bytes = pose_database_bytes(db);
      spec.manifest["pose_database"] = pose_database_entry(bytes, db);
      replace_file(fs::path(dir) / kPoseDatabaseFile, bytes);
    }
  }
  const std::string bytes = native_weights_bytes(*vae);
  record_native_weights(spec.manifest, bytes);
  replace_file(fs::path(dir) / kNativeWeightsFile, bytes);
  replace_file(fs::path(dir) / "manifest.json", spec.manifest.dump(1) + "\n");
}

}  // namespace motion
