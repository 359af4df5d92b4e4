#include "model/generate/generator_base.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/generate/latent_noise.h"
#include "model/generate/steering.h"

namespace motion {

void check_pose_values(const double* values, size_t count, const std::vector<std::string>& channel_names,
                       const std::string& field) {
  if (count != channel_names.size())
    throw InvalidArgument(fmt::format("{}: expected {} values (one per channel), got {}", field,
                                      channel_names.size(), count));
  for (size_t i = 0; i < count; ++i)
    if (!std::isfinite(values[i]) || std::abs(values[i]) > kMaxPoseValue)
      throw InvalidArgument(fmt::format("{}[{}] ({}): {} is not a finite pose value within +-{:g}", field, i,
                                        channel_names[i], values[i], kMaxPoseValue));
}

GeneratorBase::GeneratorBase(ModelSpec spec, bool joint_limits, bool filters)
    : spec_(std::move(spec)), state_size_(spec_.train.model.state_size()),
      noise_rho_(noise_correlation(spec_.train.noise_halflife, spec_.train.data.fps)),
      joint_limits_(joint_limits) {
  if (filters && spec_.train.filters.enabled())
    filters_ = MotionFilters(spec_.train.filters, std::move(spec_.pose_database), spec_.train.data.fps);
  if (filters && spec_.train.filters.foot_lock_halflife > 0) {
    if (!spec_.foot_ground)
      throw InvalidArgument("filters: foot_lock_halflife is on but the manifest of " + spec_.dir +
                            " has no foot_ground (run `motion-train export DIR`)");
    foot_lock_ = FootLock(spec_.layout.skeleton, spec_.layout.up_axis, *spec_.foot_ground,
                          spec_.train.filters, spec_.train.data.fps);
  }
  const Skeleton& sk = spec_.layout.skeleton;
  info_.version = std::filesystem::path(spec_.dir).filename().string();
  if (info_.version.empty() || info_.version == ".")
    info_.version = std::filesystem::absolute(spec_.dir).parent_path().filename().string();
  info_.variant = choice_name(spec_.train.model.variant);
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
  info_.data_sources = spec_.data_sources;
  if (spec_.control) info_.control = control_range(*spec_.control);
}

SessionState GeneratorBase::start(const Seed& seed, uint64_t rng_seed, float noise_scale,
                                  StyleMode style, OutputFormat format) const {
  if (!std::isfinite(noise_scale) || noise_scale < 0 || noise_scale > kMaxNoiseScale)
    throw InvalidArgument(fmt::format("noise scale {} out of range [0, {}]", noise_scale, kMaxNoiseScale));
  SessionState s;
  s.rng.seed(rng_seed);
  s.noise_scale = noise_scale;
  s.style = style;
  s.format = format;
  const int D = spec_.layout.dim();
  std::vector<float> cur, prev;
  std::string label;  // the seed's, for an unsteered session's speed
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
    label = clip->label;
    const float* f = clip->clip.frame(frame);
    cur.assign(f, f + D);
    const float* p = clip->clip.frame(std::max(frame - 1, 0));
    prev.assign(p, p + D);
  }
  spec_.normalizer.normalize(cur);
  spec_.normalizer.normalize(prev);
  s.current = std::move(cur);
  s.previous = std::move(prev);
  s.recurrent.assign(state_size_, 0.0f);
  if (spec_.control) {
    // A dataset seed's label says how fast to go; a pose with a previous pose keeps its own speed;
    // a pose alone starts at the gentlest label's.
    const auto& speeds = spec_.control->label_speed;
    const auto it = speeds.find(label);
    const auto slowest = [&] {
      return std::min_element(speeds.begin(), speeds.end(), [](auto& a, auto& b) { return a.second < b.second; })->second;
    };
    const double speed = it != speeds.end()              ? it->second
                         : !seed.previous_pose.empty() ? root_speed(s)
                                                       : slowest();
    // Each character its own motion style unless a client asks for one.
    const auto& styles = spec_.control->styles;
    const int style = styles.empty() ? 0 : std::uniform_int_distribution<int>(0, static_cast<int>(styles.size()) - 1)(s.rng);
    s.control = {s.heading, speed, style};
  }
  return s;
}

void GeneratorBase::gather(SessionState& s, int64_t b, float* cur, float* prev, float* style,
                           float* eps, float* hidden) const {
  check_state(s);
  const int64_t D = spec_.layout.dim(), L = spec_.train.model.latent, S = spec_.train.model.step_latent();
  std::copy(s.current.begin(), s.current.end(), cur + b * D);
  std::copy(s.previous.begin(), s.previous.end(), prev + b * D);
  if (s.style == StyleMode::kOnes)
    std::fill(style + b * D, style + (b + 1) * D, 1.0f);
  else
    std::copy(s.current.begin(), s.current.end(), style + b * D);
  draw_latent_noise(s.rng, noise_rho_, s.noise_scale, s.latent_noise, eps + b * S, L);
  if (spec_.control) {
    const double unit = spec_.layout.skeleton.unit_metres;
    if (!s.control.path.empty()) follow_path(s.control, s.position[0] * unit, s.position[1] * unit);
    write_control(s, eps + b * S + L);
  }
  std::copy(s.recurrent.begin(), s.recurrent.end(), hidden + b * state_size_);
}

double GeneratorBase::root_speed(const SessionState& s) const {
  const Normalizer& z = spec_.normalizer;
  const size_t x = FeatureLayout::kDisplacement;
  return std::hypot(z.denormalized(x, s.current[x]), z.denormalized(x + 1, s.current[x + 1])) *
         spec_.layout.skeleton.unit_metres * spec_.train.data.fps;
}

// The desired future from where the session faces and how fast its root moves now, normalised
// as in training.
void GeneratorBase::write_control(const SessionState& s, float* out) const {
  desired_control(s.heading, root_speed(s), s.control, spec_.train.model.control_halflife, spec_.control->max_turn, out);
  const Normalizer& c = spec_.control->normalizer;
  for (int i = 0; i < kControlSize; ++i) out[i] = (out[i] - c.mean[i]) / c.std[i];
  const int styles = static_cast<int>(spec_.control->styles.size());
  for (int i = 0; i < styles; ++i) out[kControlSize + i] = i == s.control.style ? 1.0f : 0.0f;
}

void GeneratorBase::finish(SessionState& s, const float* next, const float* hidden,
                           std::vector<float>& out) const {
  const int D = spec_.layout.dim();
  if (filters_.active()) {
    thread_local std::vector<float> filtered;  // grows once per thread, then reused
    filtered.assign(next, next + D);
    filters_.apply(s.previous.data(), s.current.data(), filtered.data(), s.turn_mean, s.projector,
                   spec_.normalizer);
    s.previous.swap(s.current);
    s.current.assign(filtered.begin(), filtered.end());
  } else {
    s.previous.swap(s.current);
    s.current.assign(next, next + D);
  }
  clamp_to_limits(s.current);
  s.recurrent.assign(hidden, hidden + state_size_);
  // Integrate heading and planar position as from_features does (docs/MODEL.md, "Pose as a
  // signal over joints").
  const Normalizer& z = spec_.normalizer;
  const size_t h = FeatureLayout::kHeadingChange, x = FeatureLayout::kDisplacement;
  const double c = std::cos(s.heading), sn = std::sin(s.heading);
  const float dx = z.denormalized(x, s.current[x]), dz = z.denormalized(x + 1, s.current[x + 1]);
  s.position[0] += c * dx + sn * dz;
  s.position[1] += -sn * dx + c * dz;
  s.heading += z.denormalized(h, s.current[h]);
  ++s.frame;
  filters_.show(s.current, s.shown);
  if (s.format == OutputFormat::kFeatures) {
    out.assign(shown_pose(s).begin(), shown_pose(s).end());  // reuses out's storage
    return;
  }
  std::vector<double>& channels = channel_values(s);
  if (foot_lock_.active()) foot_lock_.apply(channels, s.feet);
  write_channels(s, channels, out);
}

std::vector<float> GeneratorBase::output(const SessionState& s) const {
  check_state(s);
  if (s.format == OutputFormat::kFeatures) return shown_pose(s);
  std::vector<float> out;
  write_channels(s, channel_values(s), out);
  return out;
}

void GeneratorBase::write_channels(const SessionState& s, const std::vector<double>& channels,
                                   std::vector<float>& out) const {
  if (s.format == OutputFormat::kChannels) {
    out.assign(channels.begin(), channels.end());
    return;
  }
  thread_local std::vector<Mat3> rot;
  thread_local std::vector<Vec3> pos;
  forward_kinematics(spec_.layout.skeleton, channels.data(), rot, pos);
  out.resize(3 * pos.size());
  const double unit = spec_.layout.skeleton.unit_metres;
  for (size_t j = 0; j < pos.size(); ++j)
    for (int a = 0; a < 3; ++a) out[3 * j + a] = static_cast<float>(pos[j][a] * unit);
}

// Joint limits: every channel stays within the training range widened by kLimitMargin. Without
// this, small drifts of near-constant channels (finger joints) grow without bound in long
// rollouts (docs/MODEL.md, "Deviations from the paper": joint limits).
void GeneratorBase::clamp_to_limits(std::vector<float>& features) const {
  if (!joint_limits_ || spec_.limit_min.empty()) return;
  for (size_t d = 0; d < features.size(); ++d) {
    const float lo = spec_.limit_min[d], hi = spec_.limit_max[d], margin = kLimitMargin * (hi - lo);
    features[d] = std::clamp(features[d], lo - margin, hi + margin);
  }
}

// BVH channel values of the state's shown pose at its integrated heading and position, in a
// buffer of the calling thread (valid until its next call): nothing is allocated per frame.
std::vector<double>& GeneratorBase::channel_values(const SessionState& s) const {
  thread_local std::vector<float> features;
  thread_local std::vector<double> channels;
  thread_local std::vector<Vec3> euler;
  features = shown_pose(s);  // reuses the buffer's storage
  spec_.normalizer.denormalize(features);
  channels.resize(spec_.layout.skeleton.channel_count());
  euler.assign(spec_.layout.skeleton.joints.size(), Vec3{});  // each frame's angles nearest zero
  frame_channels(spec_.layout, features.data(), s.heading, s.position[0], s.position[1], euler,
                 channels.data());
  return channels;
}

void GeneratorBase::check_state(const SessionState& s) const {
  const size_t D = spec_.layout.dim();
  if (s.current.size() != D || s.previous.size() != D || (!s.shown.empty() && s.shown.size() != D) ||
      s.recurrent.size() != static_cast<size_t>(state_size_))
    throw InvalidArgument(fmt::format("session state has {}/{} pose values and {} recurrent values; model {} needs {} and {}",
                                      s.current.size(), s.previous.size(), s.recurrent.size(), info_.version, D,
                                      state_size_));
}

// A caller's BVH pose (and optional previous pose) -> raw features; the session continues
// from the pose's own heading and planar position.
void GeneratorBase::pose_features(const Seed& seed, std::vector<float>& cur,
                                  std::vector<float>& prev, SessionState& s) const {
  const Skeleton& sk = spec_.layout.skeleton;
  check_pose_values(seed.pose.data(), seed.pose.size(), info_.channel_names, "seed.pose");
  const bool two = !seed.previous_pose.empty();
  if (two) check_pose_values(seed.previous_pose.data(), seed.previous_pose.size(), info_.channel_names,
                             "seed.previous_pose");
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

}  // namespace motion
