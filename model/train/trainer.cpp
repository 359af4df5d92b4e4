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
#include <torch/torch.h>

#include "model/data/error.h"
#include "model/net/motion_vae.h"
#include "model/net/window_discriminator.h"
#include "model/train/checkpoint.h"
#include "model/train/losses.h"
#include "model/train/pose_database.h"
#include "model/runtime/native_weights.h"
#include "model/train/recovery_key.h"

namespace motion {

namespace fs = std::filesystem;

// Normalised frames of a split in one tensor, with the start frames of every training window.
struct Frames {
  torch::Tensor x;               // (N, D)
  std::vector<int64_t> starts;   // frame t of each window: needs t+rollout inside the clip
  std::vector<int64_t> previous; // index of x_t-1 for each start (x_t itself at a clip's start)
  std::vector<std::vector<size_t>> by_label;  // indices into starts, one list per label
  // The same per label and source trial (its mirrored copy and resampling phases together).
  std::vector<std::vector<std::vector<size_t>>> by_trial;
};

static Frames make_frames(const std::vector<FeatureClip>& clips, const Normalizer& normalizer,
                          int rollout) {
  Frames f;
  std::vector<float> all;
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
    normalizer.normalize(v);
    all.insert(all.end(), v.begin(), v.end());
    for (int t = 0; t + rollout < clip.frames; ++t) {
      f.by_label[slot].push_back(f.starts.size());
      f.by_trial[slot][trial].push_back(f.starts.size());
      f.starts.push_back(offset + t);
      f.previous.push_back(offset + (t > 0 ? t - 1 : 0));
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

struct Trainer::Impl {
  TrainConfig config;
  Dataset dataset;
  PoseShape shape;
  MotionVae vae{nullptr};
  Discriminator disc{nullptr};
  WindowDiscriminator window_disc{nullptr};  // only with train.w_window > 0
  std::unique_ptr<torch::optim::Adam> vae_opt, disc_opt, window_opt;
  at::Generator gen;             // all of training's torch randomness
  std::mt19937_64 sampler;       // batch sampling
  Frames train;
  // Recovery training: rollout end states (x_t, x_t-1), a ring of config.recovery_pool, and the
  // masked (x_t, x_t-1) of every training start, to find the real clip nearest to a state.
  torch::Tensor pool_cur, pool_prev, key_mask, start_keys, start_key_norms;
  int64_t pool_size = 0, pool_next = 0;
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
    disc->least_squares = config.gan == "least_squares";
    vae_opt = std::make_unique<torch::optim::Adam>(
        vae->parameters(),
        torch::optim::AdamOptions(config.lr_vae).weight_decay(config.weight_decay));
    disc_opt = std::make_unique<torch::optim::Adam>(disc->parameters(),
                                                    torch::optim::AdamOptions(config.lr_disc));
    if (config.w_window > 0) {
      window_disc = WindowDiscriminator(shape.dim);
      window_opt = std::make_unique<torch::optim::Adam>(window_disc->parameters(),
                                                        torch::optim::AdamOptions(config.lr_disc));
    }
    train = make_frames(dataset.train, dataset.normalizer, config.rollout);
    if (train.starts.empty())
      throw InvalidArgument("no training clip is longer than rollout + 1 = " +
                            std::to_string(config.rollout + 1) + " frames");
    // Checked even without recovery: a misspelt joint must not pass silently.
    const std::vector<bool> key = recovery_key(dataset.layout, shape.modelled, config.recovery_match,
                                               config.recovery_ignore);
    if (config.recovery > 0) {
      std::vector<float> key_values(key.begin(), key.end());
      const auto mask = torch::tensor(key_values);
      key_mask = torch::cat({mask, mask});
      start_keys = torch::cat({train.x.index_select(0, torch::tensor(train.starts, torch::kLong)),
                               train.x.index_select(0, torch::tensor(train.previous, torch::kLong))},
                              1) * key_mask;
      start_key_norms = start_keys.pow(2).sum(1);
      pool_cur = torch::zeros({config.recovery_pool, shape.dim});
      pool_prev = torch::zeros_like(pool_cur);
    }
  }

  // Index into train.starts of the training start nearest to each state (x_t, x_t-1) (masked
  // squared distance), and that distance per feature.
  std::pair<std::vector<int64_t>, double> nearest_starts(const torch::Tensor& cur,
                                                         const torch::Tensor& prev) const {
    const auto query = torch::cat({cur, prev}, 1) * key_mask;
    // |q - k|^2 = |q|^2 - 2 q.k + |k|^2; |q|^2 does not change the argmin.
    const auto [best, where] = (start_key_norms - 2 * torch::mm(query, start_keys.t())).min(1);
    const double distance =
        ((best + query.pow(2).sum(1)).mean() / key_mask.sum()).item<double>();
    std::vector<int64_t> nearest(where.data_ptr<int64_t>(), where.data_ptr<int64_t>() + where.size(0));
    return {nearest, distance};
  }

  void remember(const torch::Tensor& cur, const torch::Tensor& prev) {
    const int64_t n = cur.size(0), capacity = pool_cur.size(0);
    auto slots = (torch::arange(n, torch::kLong) + pool_next) % capacity;
    pool_cur.index_copy_(0, slots, cur);
    pool_prev.index_copy_(0, slots, prev);
    pool_next = (pool_next + n) % capacity;
    pool_size = std::min(capacity, pool_size + n);
  }

  torch::Tensor inference_style(const torch::Tensor& cur) const {
    return config.style_mode == "ones" ? torch::ones_like(cur) : cur;
  }

  template <class T>
  const T& pick_one(const std::vector<T>& items) {
    return items[std::uniform_int_distribution<size_t>(0, items.size() - 1)(sampler)];
  }

  nlohmann::json train_step() {
    const int B = config.batch, K = config.rollout;
    if (config.lr_vae_final > 0) set_options(*vae_opt, vae_learning_rate(config, step), config.weight_decay);
    std::uniform_int_distribution<size_t> pick(0, train.starts.size() - 1);
    std::vector<int64_t> start(B), prev_index(B);
    for (int b = 0; b < B; ++b) {
      size_t i;
      if (config.sampling == "labels") {
        i = pick_one(pick_one(train.by_label));
      } else if (config.sampling == "trials") {
        i = pick_one(pick_one(pick_one(train.by_trial)));
      } else {
        i = pick(sampler);
      }
      start[b] = train.starts[i];
      prev_index[b] = train.previous[i];
    }
    // The first R rows start from pooled states of the model's own, taught the nearest real clip.
    const int R = config.recovery > 0 && pool_size >= B ? static_cast<int>(std::lround(B * config.recovery)) : 0;
    torch::Tensor pooled_cur, pooled_prev;
    double pool_distance = 0;
    if (R > 0) {
      std::uniform_int_distribution<int64_t> from_pool(0, pool_size - 1);
      std::vector<int64_t> rows(R);
      for (auto& r : rows) r = from_pool(sampler);
      const auto row_index = torch::tensor(rows, torch::kLong);
      pooled_cur = pool_cur.index_select(0, row_index);
      pooled_prev = pool_prev.index_select(0, row_index);
      auto [nearest, distance] = nearest_starts(pooled_cur, pooled_prev);
      pool_distance = distance;
      for (int r = 0; r < R; ++r) {
        start[r] = train.starts[nearest[r]];
        prev_index[r] = train.previous[nearest[r]];
      }
    }
    auto index = torch::tensor(start, torch::kLong);
    // The real x_t and x_t-1 the targets continue, and the clean ones the model starts from (the
    // same but for pooled rows); the model reads them with input noise, the losses without.
    const auto clip_cur = train.x.index_select(0, index);
    const auto clip_prev = train.x.index_select(0, torch::tensor(prev_index, torch::kLong));
    auto clean_cur = clip_cur, clean_prev = clip_prev;
    if (R > 0) {
      clean_cur = torch::cat({pooled_cur, clip_cur.narrow(0, R, B - R)});
      clean_prev = torch::cat({pooled_prev, clip_prev.narrow(0, R, B - R)});
    }
    auto cur = clean_cur, prev = clean_prev;
    const auto mask = vae->packer.mask();
    if (config.input_noise > 0) {
      auto noise = config.input_noise * torch::randn(cur.sizes(), gen) * mask;
      cur = cur + noise;
      prev = prev + (config.input_noise_mode == "shared"
                         ? noise
                         : config.input_noise * torch::randn(prev.sizes(), gen) * mask);
    }
    torch::Tensor hidden, loss_t = torch::zeros({}), loss_kl = torch::zeros({}),
                          loss_adv = torch::zeros({}), loss_speed = torch::zeros({}),
                          loss_accel = torch::zeros({}), loss_window = torch::zeros({});
    // The discriminator's real and generated (x_t, x_t+1) pairs.
    std::vector<torch::Tensor> fake_cur, fake_next, real_cur, real_next;
    auto real = clip_cur, from = clean_cur;
    // The last generated and real step (x_t - x_t-1), for the acceleration term; clean at k = 0.
    auto real_step = clip_cur - clip_prev;
    auto generated_step = clean_cur - clean_prev;
    const double warm = config.kl_warmup > 0 ? std::min(1.0, double(step) / config.kl_warmup) : 1.0;
    for (int k = 0; k < K; ++k) {
      auto target = train.x.index_select(0, index + (k + 1));
      auto style = target;
      if (config.style_dropout > 0) {
        auto drop = torch::rand({B, 1}, gen) < config.style_dropout;
        style = torch::where(drop, inference_style(cur), target);
      }
      auto eps = torch::randn({B, config.model.latent}, gen);
      auto out = vae->forward(cur, prev, style, eps, hidden, target);
      loss_t = loss_t + temporal_loss(out.next, target, mask);
      loss_kl = loss_kl + kl_loss(out.mu, out.logvar, config.free_bits);
      // At k = 0 the input carries input noise; the change the model made is from the clean pose.
      if (k > 0) from = cur;
      if (config.w_d > 0) loss_adv = loss_adv + adversarial_loss(disc->forward(from, out.next));
      const auto step_generated = out.next - from, step_real = target - real;
      if (config.w_speed > 0)
        loss_speed = loss_speed + speed_loss(vae->packer.rms(step_generated), vae->packer.rms(step_real));
      if (config.w_accel > 0)
        loss_accel = loss_accel + speed_loss(vae->packer.rms(step_generated - generated_step),
                                             vae->packer.rms(step_real - real_step));
      generated_step = step_generated;
      real_step = step_real;
      fake_cur.push_back(from.detach());
      fake_next.push_back(out.next);
      real_cur.push_back(real);
      real_next.push_back(target);
      real = target;
      prev = cur;
      cur = out.next;
      hidden = out.hidden;
    }
    // Until the pool is full every row's end state enters it; then, chained, only the pooled
    // rows', so over steps the pool holds the states of ever longer generations.
    if (config.recovery > 0) {
      const int64_t n = config.recovery_chain && R > 0 && pool_size == pool_cur.size(0) ? R : B;
      remember(cur.detach().narrow(0, 0, n), from.detach().narrow(0, 0, n));
    }
    loss_t = loss_t / K;
    loss_kl = loss_kl / K;
    loss_adv = loss_adv / K;
    loss_speed = loss_speed / K;
    loss_accel = loss_accel / K;
    // The rollout's generated window against the real clip it should have followed, (B, K, D).
    torch::Tensor fake_window, real_window;
    if (window_disc) {
      fake_window = torch::stack(fake_next, 1);
      real_window = torch::stack(real_next, 1);
      loss_window = adversarial_loss(window_disc->forward(fake_window));
    }
    auto loss = config.w_t * loss_t + config.w_kl * warm * loss_kl + config.w_d * loss_adv +
                config.w_speed * loss_speed + config.w_accel * loss_accel +
                config.w_window * loss_window;
    vae_opt->zero_grad();
    loss.backward();
    if (config.clip_grad > 0) torch::nn::utils::clip_grad_norm_(vae->parameters(), config.clip_grad);
    vae_opt->step();

    auto d_loss = discriminator_loss(disc->forward(torch::cat(real_cur), torch::cat(real_next)),
                                     disc->forward(torch::cat(fake_cur), torch::cat(fake_next).detach()));
    disc_opt->zero_grad();
    d_loss.backward();
    if (config.clip_grad > 0) torch::nn::utils::clip_grad_norm_(disc->parameters(), config.clip_grad);
    disc_opt->step();
    nlohmann::json losses = {{"loss_t", loss_t.item<double>()}, {"loss_kl", loss_kl.item<double>()},
                             {"loss_adv", loss_adv.item<double>()}, {"loss_d", d_loss.item<double>()},
                             {"loss_speed", loss_speed.item<double>()}, {"loss_accel", loss_accel.item<double>()}};
    if (window_disc) {
      auto window_d_loss = discriminator_loss(window_disc->forward(real_window),
                                              window_disc->forward(fake_window.detach()));
      window_opt->zero_grad();
      window_d_loss.backward();
      if (config.clip_grad > 0) torch::nn::utils::clip_grad_norm_(window_disc->parameters(), config.clip_grad);
      window_opt->step();
      losses["loss_window"] = loss_window.item<double>();
      losses["loss_window_d"] = window_d_loss.item<double>();
    }
    ++step;
    // How far the pooled states are from the data (per-feature squared distance): the drift.
    if (config.recovery > 0) losses["pool_distance"] = pool_distance;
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
    const Dataset::Pairs pairs = dataset.pairs(split == "validation" ? dataset.validation
                                               : split == "train"    ? dataset.train
                                                                     : dataset.test);
    const int64_t N = static_cast<int64_t>(pairs.count()), D = pairs.dim;
    auto as_tensor = [&](const std::vector<float>& v) {
      return torch::from_blob(const_cast<float*>(v.data()), {N, D}).clone();
    };
    auto prev = as_tensor(pairs.prev), cur = as_tensor(pairs.cur), next = as_tensor(pairs.next);
    const auto mask = vae->packer.mask();
    at::Generator fixed = at::detail::createCPUGenerator(12345);
    double sampled = 0, mean = 0;
    vae->eval();
    for (int64_t i = 0; i < N; i += 2048) {
      const int64_t n = std::min<int64_t>(2048, N - i);
      auto c = cur.narrow(0, i, n), p = prev.narrow(0, i, n), x = next.narrow(0, i, n);
      auto eps = torch::randn({n, config.model.latent}, fixed);
      sampled += temporal_loss(vae->forward(c, p, inference_style(c), eps).next, x, mask).item<double>() * n;
      mean += temporal_loss(vae->forward(c, p, inference_style(c), torch::zeros_like(eps)).next, x, mask)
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
      if (pool_cur.defined()) {
        state.write("pool_cur", pool_cur);
        state.write("pool_prev", pool_prev);
      }
      if (window_disc) {
        torch::serialize::OutputArchive window_weights, window_state;
        window_disc->save(window_weights);
        window_opt->save(window_state);
        state.write("window_disc", window_weights);
        state.write("window_opt", window_state);
      }
      state.save_to((fs::path(tmp) / "trainer.pt").string());
      std::ofstream(fs::path(tmp) / "trainer.json")
          << nlohmann::json{{"step", step},          {"seconds", seconds}, {"sampler", rng.str()},
                            {"pool_size", pool_size}, {"pool_next", pool_next}}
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
    // root_path and root_height change what the network reads, not its weights' shapes: a stage
    // may switch them.
    auto model_json = [](ModelConfig m) {
      m.root_path.clear();
      m.root_height.clear();
      return nlohmann::json(m);
    };
    // data_root is where the data are, not which: a run may move (the normaliser check below).
    auto data_json = [](DatasetConfig d) {
      d.data_root.clear();
      return nlohmann::json(d);
    };
    if (data_json(spec.train.data) != data_json(saved.data) ||
        model_json(spec.train.model) != model_json(saved.model) || spec.train.seed != saved.seed)
      throw InvalidArgument(dir + ": a resumed run keeps its data, model and seed");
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
    if (impl->pool_cur.defined() && archive.try_read("pool_cur", pool_cur) &&
        archive.try_read("pool_prev", pool_prev) && pool_cur.sizes() == impl->pool_cur.sizes() &&
        pool_prev.sizes() == impl->pool_prev.sizes()) {
      impl->pool_cur = pool_cur;
      impl->pool_prev = pool_prev;
      impl->pool_size = state.value("pool_size", int64_t{0});
      impl->pool_next = state.value("pool_next", int64_t{0});
    }
    // Likewise a run saved without the window discriminator starts with a new one.
    torch::serialize::InputArchive window_weights, window_state;
    if (impl->window_disc && archive.try_read("window_disc", window_weights) &&
        archive.try_read("window_opt", window_state)) {
      impl->window_disc->load(window_weights);
      impl->window_opt->load(window_state);
      set_options(*impl->window_opt, impl->config.lr_disc);
    }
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
    if (filters->projection > 0) {
      const PoseDatabase db = build_pose_database(dataset, *filters);
      const std::string bytes = pose_database_bytes(db);
      spec.manifest["pose_database"] = pose_database_entry(bytes, db);
      replace_file(fs::path(dir) / kPoseDatabaseFile, bytes);
    }
  }
  MotionVae vae(spec.train.model, PoseShape::make(spec.layout.joint_of, spec.normalizer.constant));
  load_module((fs::path(dir) / "weights.pt").string(), *vae, "vae");
  const std::string bytes = native_weights_bytes(*vae);
  record_native_weights(spec.manifest, bytes);
  replace_file(fs::path(dir) / kNativeWeightsFile, bytes);
  replace_file(fs::path(dir) / "manifest.json", spec.manifest.dump(1) + "\n");
}

}  // namespace motion
