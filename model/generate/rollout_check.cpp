#include "model/generate/rollout_check.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "model/data/kinematics.h"
#include "model/generate/model_spec.h"

namespace motion {

namespace {

// Root-relative joint positions (metres) of one raw feature frame with heading and planar
// position removed.
std::vector<double> local_positions(const FeatureLayout& layout, const float* raw) {
  FeatureClip clip;
  clip.dim = layout.dim();
  clip.frames = 1;
  clip.values.assign(raw, raw + clip.dim);
  clip.values[FeatureLayout::kHeadingChange] = 0;
  clip.values[FeatureLayout::kDisplacement] = 0;
  clip.values[FeatureLayout::kDisplacement + 1] = 0;
  const Motion m = from_features(layout, clip, 1.0 / 30, 0, 0, 0);
  std::vector<double> p = joint_positions(layout.skeleton, m.values.data());
  for (size_t j = p.size() / 3; j-- > 0;)
    for (int a = 0; a < 3; ++a) p[j * 3 + a] -= p[a];
  return p;
}

struct BodyMotion {
  double speed = 0;        // m/s, mean over frames and non-root joints of the root-relative speed
  double foot_height = 0;  // m, mean over frames of the lowest joint's height above y = 0
};

// One forward-kinematics pass over raw feature frames [first, first + frames): the joints' speed
// relative to the root (heading removed), and the feet's clearance, which a body floating above
// its legs' reach or a crouch with lifted feet raises.
BodyMotion body_motion(const FeatureLayout& layout, const std::vector<float>& raw, int first,
                       int frames, double fps) {
  BodyMotion m;
  if (frames < 1) return m;
  const int D = layout.dim();
  double sum = 0, clearance = 0;
  std::vector<double> before;
  size_t J = 0;
  for (int f = first; f < first + frames; ++f) {
    const float* x = raw.data() + static_cast<size_t>(f) * D;
    std::vector<double> now = local_positions(layout, x);
    J = now.size() / 3;
    double lowest = 0;  // the root itself
    for (size_t j = 1; j < J; ++j) lowest = std::min(lowest, now[3 * j + layout.up_axis]);
    clearance += x[FeatureLayout::kHeight] * layout.skeleton.unit_metres + lowest;
    if (f > first)
      for (size_t j = 1; j < J; ++j)
        sum += std::hypot(now[3 * j] - before[3 * j], now[3 * j + 1] - before[3 * j + 1],
                          now[3 * j + 2] - before[3 * j + 2]);
    before.swap(now);
  }
  if (frames >= 2) m.speed = sum * fps / (static_cast<double>(frames - 1) * (J - 1));
  m.foot_height = clearance / frames;
  return m;
}

struct RootPath {
  double speed, turn_rate, height;  // m/s, deg/s, m
};

// Planar root speed, net turn rate and mean root height of raw feature frames [0, frames).
RootPath root_path(const FeatureLayout& layout, const float* raw, int frames, double fps) {
  const int D = layout.dim();
  double distance = 0, heading = 0, height = 0;
  for (int f = 0; f < frames; ++f) {
    const float* x = raw + static_cast<size_t>(f) * D;
    distance += std::hypot(x[FeatureLayout::kDisplacement], x[FeatureLayout::kDisplacement + 1]);
    heading += x[FeatureLayout::kHeadingChange];
    height += x[FeatureLayout::kHeight];
  }
  const double seconds = std::max(1, frames) / fps, metres = layout.skeleton.unit_metres;
  return {distance * metres / seconds, std::abs(heading) * 180 / M_PI / seconds,
          height * metres / std::max(1, frames)};
}

// Mean |x| over the channels that are not constant: how far a normalised frame is from the data's mean.
double mean_magnitude(const float* x, const std::vector<bool>& constant) {
  double sum = 0;
  int terms = 0;
  for (size_t d = 0; d < constant.size(); ++d)
    if (!constant[d]) sum += std::abs(x[d]), ++terms;
  return sum / std::max(1, terms);
}

}  // namespace

bool RolloutReport::pass() const {
  if (results.empty()) return false;
  for (const auto& r : results)
    if (!r.finite || r.frozen || r.exploded) return false;
  return true;
}

double mean_joint_speed(const std::string& model_dir, const std::vector<float>& raw, int frames) {
  const ModelSpec spec = read_model_spec(model_dir);
  return body_motion(spec.layout, raw, 0, frames, spec.train.data.fps).speed;
}

RolloutReport check_rollouts(const std::string& model_dir, const RolloutOptions& o, int threads) {
  const ModelSpec spec = read_model_spec(model_dir);
  const auto generator = load_engine(o.engine, model_dir, threads, o.joint_limits, o.filters);
  const int D = spec.layout.dim();
  const double fps = spec.train.data.fps;
  RolloutReport report;
  report.style = o.style.value_or(generator->info().default_style);
  // Real statistics over the test seed clips: speed, and per-channel range (normalised units).
  std::vector<float> lo(D, std::numeric_limits<float>::max()), hi(D, -std::numeric_limits<float>::max());
  double speed_sum = 0, speed_frames = 0, drift_sum = 0, frames = 0;
  std::map<std::string, std::pair<double, double>> label_speed;  // label -> (sum, frames)
  report.real_root_height_min = std::numeric_limits<double>::max();
  report.real_root_height_max = -std::numeric_limits<double>::max();
  for (const SeedClip& s : spec.seeds) {
    const BodyMotion body = body_motion(spec.layout, s.clip.values, 0, s.clip.frames, fps);
    speed_sum += body.speed * (s.clip.frames - 1);
    report.real_foot_height += body.foot_height * s.clip.frames;
    speed_frames += s.clip.frames - 1;
    label_speed[s.label].first += body.speed * (s.clip.frames - 1);
    label_speed[s.label].second += s.clip.frames - 1;
    std::vector<float> v(s.clip.values);
    spec.normalizer.normalize(v);
    for (size_t i = 0; i < v.size(); ++i) {
      lo[i % D] = std::min(lo[i % D], v[i]);
      hi[i % D] = std::max(hi[i % D], v[i]);
    }
    frames += s.clip.frames;
    const RootPath path = root_path(spec.layout, s.clip.values.data(), s.clip.frames, fps);
    report.real_root_speed += path.speed / spec.seeds.size();
    report.real_turn_rate += path.turn_rate / spec.seeds.size();
    for (int f = 0; f < s.clip.frames; ++f) {
      drift_sum += mean_magnitude(v.data() + static_cast<size_t>(f) * D, spec.normalizer.constant);
      const double height = s.clip.frame(f)[FeatureLayout::kHeight] * spec.layout.skeleton.unit_metres;
      report.real_root_height_min = std::min(report.real_root_height_min, height);
      report.real_root_height_max = std::max(report.real_root_height_max, height);
    }
  }
  report.real_speed = speed_sum / std::max(1.0, speed_frames);
  for (const auto& [label, sum] : label_speed) report.real_label_speed[label] = sum.first / std::max(1.0, sum.second);
  report.real_drift = drift_sum / std::max(1.0, frames);
  report.real_foot_height /= std::max(1.0, frames);
  // The real range is that of all real frames the checkpoint describes: the test seeds and,
  // when recorded, the training split (manifest "limits").
  for (size_t d = 0; d < spec.limit_min.size(); ++d) {
    lo[d] = std::min(lo[d], spec.limit_min[d]);
    hi[d] = std::max(hi[d], spec.limit_max[d]);
  }

  std::vector<SessionState> states;
  for (const SeedClip& s : spec.seeds) {
    if (o.max_seeds > 0 && static_cast<int>(states.size()) >= o.max_seeds) break;
    Seed seed;
    seed.kind = Seed::Kind::kDataset;
    seed.trial = s.trial;
    seed.frame = std::min(o.seed_frame, s.clip.frames - 1);
    states.push_back(generator->start(seed, o.rng_seed + states.size(), o.noise_scale, report.style,
                                      OutputFormat::kFeatures));
    RolloutResult r;
    r.trial = s.trial;
    r.label = s.label;
    report.results.push_back(r);
  }
  std::vector<SessionState*> batch;
  for (auto& s : states) batch.push_back(&s);
  std::vector<std::vector<float>> out;
  const int tail = std::min(o.tail, o.frames);
  std::vector<std::vector<float>> tail_raw(states.size());
  std::vector<double> excess(states.size(), -std::numeric_limits<double>::max());
  std::vector<int> worst(states.size(), 0);
  std::vector<double> drift(states.size(), 0);
  for (int f = 0; f < o.frames; ++f) {
    generator->step(batch, out);
    for (size_t i = 0; i < states.size(); ++i) {
      RolloutResult& r = report.results[i];
      if (!r.finite) continue;
      for (int d = 0; d < D; ++d) {
        const float v = out[i][d];
        if (!std::isfinite(v)) {
          r.finite = false;
          break;
        }
        if (spec.normalizer.constant[d]) continue;
        const double range = std::max(1e-6f, hi[d] - lo[d]);
        const double e = std::max(lo[d] - 0.25 * range - v, v - hi[d] - 0.25 * range) / range;
        if (e > excess[i]) excess[i] = e, worst[i] = d;
      }
      if (f >= o.frames - tail) {
        drift[i] += mean_magnitude(out[i].data(), spec.normalizer.constant) / tail;
        std::vector<float> raw(out[i]);
        spec.normalizer.denormalize(raw);
        tail_raw[i].insert(tail_raw[i].end(), raw.begin(), raw.end());
      }
    }
  }
  for (size_t i = 0; i < states.size(); ++i) {
    RolloutResult& r = report.results[i];
    r.worst_channel = spec.layout.names[worst[i]];
    r.worst_excess = excess[i];
    r.exploded = !r.finite || excess[i] > 0;
    r.tail_drift = r.finite ? drift[i] : std::numeric_limits<double>::infinity();
    if (r.finite) {
      const BodyMotion body = body_motion(spec.layout, tail_raw[i], 0, tail, fps);
      r.tail_speed = body.speed;
      r.tail_foot_height = body.foot_height;
      const RootPath path = root_path(spec.layout, tail_raw[i].data(), tail, fps);
      r.tail_root_speed = path.speed;
      r.tail_turn_rate = path.turn_rate;
      r.tail_root_height = path.height;
    }
    r.frozen = r.tail_speed < 0.5 * report.real_label_speed.at(r.label);
  }
  return report;
}

}  // namespace motion
