// The torch implementation of the Generator interface: one batched forward pass per step.
#include "model/generate/generator.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <torch/torch.h>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/net/motion_vae.h"
#include "model/train/checkpoint.h"

namespace motion {

namespace {

constexpr float kMaxNoiseScale = 10;

class TorchGenerator : public Generator {
 public:
  TorchGenerator(ModelSpec spec, int threads, bool joint_limits)
      : spec_(std::move(spec)), threads_(threads), joint_limits_(joint_limits) {
    if (threads < 1 || threads > 256)
      throw InvalidArgument("generator threads " + std::to_string(threads) + " out of range [1, 256]");
    at::set_num_threads(threads_);
    shape_ = PoseShape::make(spec_.layout.joint_of, spec_.normalizer.constant);
    vae_ = MotionVae(spec_.train.model, shape_);
    load_module((std::filesystem::path(spec_.dir) / "weights.pt").string(), *vae_, "vae");
    vae_->eval();
    const Skeleton& sk = spec_.layout.skeleton;
    info_.version = std::filesystem::path(spec_.dir).filename().string();
    if (info_.version.empty() || info_.version == ".")
      info_.version = std::filesystem::absolute(spec_.dir).parent_path().filename().string();
    info_.variant = spec_.train.model.variant;
    info_.bvh_hierarchy = bvh_hierarchy(sk);
    for (const Joint& j : sk.joints) {
      info_.joint_names.push_back(j.name);
      info_.joint_parents.push_back(j.parent);
    }
    info_.channel_names = sk.channel_names();
    info_.feature_names = spec_.layout.names;
    info_.fps = spec_.train.data.fps;
    info_.unit_metres = sk.unit_metres;
    info_.default_style = spec_.manifest.at("default_style") == "ones" ? StyleMode::kOnes
                                                                       : StyleMode::kCurrent;
    for (const SeedClip& s : spec_.seeds) {
      info_.seed_trials.push_back(s.trial);
      info_.seed_trial_frames.push_back(s.clip.frames);
      info_.seed_trial_labels.push_back(s.label);
    }
  }

  const ModelInfo& info() const override { return info_; }

  SessionState start(const Seed& seed, uint64_t rng_seed, float noise_scale, StyleMode style,
                     OutputFormat format) const override {
    if (!std::isfinite(noise_scale) || noise_scale < 0 || noise_scale > kMaxNoiseScale)
      throw InvalidArgument("noise scale " + std::to_string(noise_scale) + " out of range [0, 10]");
    SessionState s;
    s.rng.seed(rng_seed);
    s.noise_scale = noise_scale;
    s.style = style;
    s.format = format;
    const int D = spec_.layout.dim();
    std::vector<float> cur, prev;
    if (seed.kind == Seed::Kind::kPose) {
      pose_features(seed, cur, prev, s);
    } else {
      const SeedClip* clip = nullptr;
      int frame = seed.frame;
      if (seed.kind == Seed::Kind::kDataset) {
        for (const SeedClip& c : spec_.seeds)
          if (c.trial == seed.trial) clip = &c;
        if (!clip) throw NotFound("seed trial '" + seed.trial + "' is not in the model's seed set");
        if (frame < 0 || frame >= clip->clip.frames)
          throw NotFound("seed frame " + std::to_string(frame) + " out of range [0, " +
                         std::to_string(clip->clip.frames) + ") of trial " + seed.trial);
      } else {
        std::mt19937_64 pick(rng_seed ^ 0x9e3779b97f4a7c15ull);
        clip = &spec_.seeds[std::uniform_int_distribution<size_t>(0, spec_.seeds.size() - 1)(pick)];
        frame = std::uniform_int_distribution<int>(0, clip->clip.frames - 1)(pick);
      }
      const float* f = clip->clip.frame(frame);
      cur.assign(f, f + D);
      const float* p = clip->clip.frame(std::max(frame - 1, 0));
      prev.assign(p, p + D);
    }
    spec_.normalizer.normalize(cur);
    spec_.normalizer.normalize(prev);
    s.current = std::move(cur);
    s.previous = std::move(prev);
    s.recurrent.assign(vae_->state_size(), 0.0f);
    return s;
  }

  void step(const std::vector<SessionState*>& states,
            std::vector<std::vector<float>>& out) const override {
    out.resize(states.size());
    if (states.empty()) return;
    const int64_t B = static_cast<int64_t>(states.size()), D = spec_.layout.dim();
    const int64_t L = spec_.train.model.latent, H = vae_->state_size();
    std::vector<float> cur(B * D), prev(B * D), style(B * D), eps(B * L), hidden(B * std::max<int64_t>(H, 1));
    for (int64_t b = 0; b < B; ++b) {
      SessionState& s = *states[b];
      check_state(s);
      std::copy(s.current.begin(), s.current.end(), cur.begin() + b * D);
      std::copy(s.previous.begin(), s.previous.end(), prev.begin() + b * D);
      if (s.style == StyleMode::kOnes)
        std::fill(style.begin() + b * D, style.begin() + (b + 1) * D, 1.0f);
      else
        std::copy(s.current.begin(), s.current.end(), style.begin() + b * D);
      std::normal_distribution<float> normal;
      for (int64_t i = 0; i < L; ++i) eps[b * L + i] = s.noise_scale * normal(s.rng);
      std::copy(s.recurrent.begin(), s.recurrent.end(), hidden.begin() + b * H);
    }
    if (at::get_num_threads() != threads_) at::set_num_threads(threads_);
    c10::InferenceMode guard;
    auto tensor = [](std::vector<float>& v, int64_t rows, int64_t cols) {
      return torch::from_blob(v.data(), {rows, cols});
    };
    auto result = vae_->forward(tensor(cur, B, D), tensor(prev, B, D), tensor(style, B, D),
                                tensor(eps, B, L), H > 0 ? tensor(hidden, B, H) : torch::Tensor());
    auto next = result.next.contiguous();
    const float* n = next.data_ptr<float>();
    torch::Tensor h = H > 0 ? result.hidden.contiguous() : torch::Tensor();
    for (int64_t b = 0; b < B; ++b) {
      SessionState& s = *states[b];
      s.previous.swap(s.current);
      s.current.assign(n + b * D, n + (b + 1) * D);
      clamp_to_limits(s.current);
      if (H > 0) s.recurrent.assign(h.data_ptr<float>() + b * H, h.data_ptr<float>() + (b + 1) * H);
      // Integrate heading and planar position as from_features does (DESIGN.md, Data).
      const std::vector<float> raw = denormalized(s.current);
      const double c = std::cos(s.heading), sn = std::sin(s.heading);
      const float dx = raw[FeatureLayout::kDisplacement], dz = raw[FeatureLayout::kDisplacement + 1];
      s.position[0] += c * dx + sn * dz;
      s.position[1] += -sn * dx + c * dz;
      s.heading += raw[FeatureLayout::kHeadingChange];
      ++s.frame;
      out[b] = output(s);
    }
  }

  std::vector<float> output(const SessionState& s) const override {
    check_state(s);
    if (s.format == OutputFormat::kFeatures) return s.current;
    const std::vector<double> channels = channel_values(s);
    if (s.format == OutputFormat::kChannels) return {channels.begin(), channels.end()};
    const std::vector<double> p = joint_positions(spec_.layout.skeleton, channels.data());
    return {p.begin(), p.end()};
  }

 private:
  // Joint limits: every channel stays within the training range widened by kLimitMargin. Without
  // this, small drifts of near-constant channels (finger joints) grow without bound in long
  // rollouts (docs/MODEL.md, "Measured").
  void clamp_to_limits(std::vector<float>& features) const {
    if (!joint_limits_ || spec_.limit_min.empty()) return;
    for (size_t d = 0; d < features.size(); ++d) {
      const float lo = spec_.limit_min[d], hi = spec_.limit_max[d], margin = kLimitMargin * (hi - lo);
      features[d] = std::clamp(features[d], lo - margin, hi + margin);
    }
  }

  std::vector<float> denormalized(const std::vector<float>& features) const {
    std::vector<float> raw(features);
    spec_.normalizer.denormalize(raw);
    return raw;
  }

  // BVH channel values of the state's current pose at its integrated heading and position.
  std::vector<double> channel_values(const SessionState& s) const {
    FeatureClip clip;
    clip.dim = spec_.layout.dim();
    clip.frames = 1;
    clip.values = denormalized(s.current);
    clip.values[FeatureLayout::kHeadingChange] = 0;  // already integrated into the state
    clip.values[FeatureLayout::kDisplacement] = 0;
    clip.values[FeatureLayout::kDisplacement + 1] = 0;
    const Motion m = from_features(spec_.layout, clip, 1.0 / info_.fps, s.heading, s.position[0],
                                   s.position[1]);
    return m.values;
  }

  void check_state(const SessionState& s) const {
    const size_t D = spec_.layout.dim();
    if (s.current.size() != D || s.previous.size() != D ||
        s.recurrent.size() != static_cast<size_t>(vae_->state_size()))
      throw InvalidArgument("session state has " + std::to_string(s.current.size()) + "/" +
                            std::to_string(s.previous.size()) + " pose values and " +
                            std::to_string(s.recurrent.size()) + " recurrent values; model " +
                            info_.version + " needs " + std::to_string(D) + " and " +
                            std::to_string(vae_->state_size()));
  }

  // A caller's BVH pose (and optional previous pose) -> raw features; the session continues
  // from the pose's own heading and planar position.
  void pose_features(const Seed& seed, std::vector<float>& cur, std::vector<float>& prev,
                     SessionState& s) const {
    const Skeleton& sk = spec_.layout.skeleton;
    const size_t C = sk.channel_count();
    auto check = [&](const std::vector<double>& pose, const char* what) {
      if (pose.size() != C)
        throw InvalidArgument(std::string(what) + " has " + std::to_string(pose.size()) +
                              " values; the model's skeleton has " + std::to_string(C) + " channels");
      for (size_t i = 0; i < C; ++i)
        if (!std::isfinite(pose[i]) || std::abs(pose[i]) > 1e6)
          throw InvalidArgument(std::string(what) + " value " + std::to_string(i) + " (" +
                                sk.channel_names()[i] + ") is not a finite pose value");
    };
    check(seed.pose, "seed pose");
    const bool two = !seed.previous_pose.empty();
    if (two) check(seed.previous_pose, "seed previous pose");
    Motion m;
    m.skeleton = sk;
    m.frame_time = 1.0 / info_.fps;
    m.frames = 2;
    m.values = two ? seed.previous_pose : seed.pose;
    m.values.insert(m.values.end(), seed.pose.begin(), seed.pose.end());
    const FeatureClip clip = to_features(spec_.layout, m);
    const int D = spec_.layout.dim();
    cur.assign(clip.frame(1), clip.frame(1) + D);
    prev.assign(clip.frame(0), clip.frame(0) + D);
    prev[FeatureLayout::kHeadingChange] = cur[FeatureLayout::kHeadingChange];  // unknown: assume steady
    prev[FeatureLayout::kDisplacement] = cur[FeatureLayout::kDisplacement];
    prev[FeatureLayout::kDisplacement + 1] = cur[FeatureLayout::kDisplacement + 1];
    const double* v = seed.pose.data() + sk.channel_offset(0);
    const Mat3 r = joint_rotation(sk.joints[0], v);
    const Vec3 p = joint_translation(sk.joints[0], v);
    s.heading = std::atan2(r[2], r[8]);
    s.position[0] = p[0];
    s.position[1] = p[2];
  }

  ModelSpec spec_;
  int threads_;
  bool joint_limits_;
  PoseShape shape_;
  mutable MotionVae vae_{nullptr};  // forward() is not const in libtorch; eval-mode forward mutates nothing
  ModelInfo info_;
};

}  // namespace

std::unique_ptr<Generator> load_generator(const std::string& model_dir, int threads,
                                          bool joint_limits) {
  return std::make_unique<TorchGenerator>(read_model_spec(model_dir), threads, joint_limits);
}

}  // namespace motion
