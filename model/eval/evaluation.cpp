#include "model/eval/evaluation.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <cmath>
#include <map>
#include <random>

#include "model/data/error.h"
#include "model/eval/diversity.h"
#include "model/eval/frechet.h"
#include "model/eval/real_data.h"
#include "model/train/train_config.h"

namespace motion::eval {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Per-replication seeds derived from the run's seed (splitmix64), so replications are
// independent and a run is reproducible.
uint64_t mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
uint64_t derive(uint64_t seed, uint64_t a, uint64_t b = 0) { return mix(mix(mix(seed) ^ a) ^ b); }

// World-coordinate window of a clip (padded with its last pose), for the kinematic checks.
PositionClip slice(const PositionClip& c, int start, int length) {
  PositionClip s{c.trial, c.label, length, c.joints, {}};
  const size_t pose = static_cast<size_t>(c.joints) * 3;
  s.values.reserve(pose * length);
  for (int t = 0; t < length; ++t) {
    const float* f = c.frame(std::min(start + t, c.frames - 1));
    s.values.insert(s.values.end(), f, f + pose);
  }
  return s;
}

FeatureSet select_rows(const FeatureSet& f, const std::vector<int>& rows) {
  FeatureSet out;
  out.dim = f.dim;
  out.values.reserve(rows.size() * f.dim);
  for (int r : rows) out.values.insert(out.values.end(), f.row(r), f.row(r) + f.dim);
  return out;
}

// Windows and their (clip, start) of every clip, starts every `stride` frames.
void cut_windows(const std::vector<PositionClip>& clips, const FeatureNetworkConfig& net, int stride,
                 WindowSet& windows, std::vector<std::pair<int, int>>& starts) {
  windows = WindowSet{};
  windows.length = net.window;
  starts.clear();
  for (size_t c = 0; c < clips.size(); ++c)
    for (int s : window_starts(clips[c].frames, net.window, stride)) {
      append_window(clips[c], s, net.frame, -1, windows);
      starts.emplace_back(static_cast<int>(c), s);
    }
}

// FID, diversity and kinematics of one replication's candidate windows against a reference.
struct Replicate {
  std::vector<double> fid, diversity, speed, acceleration, mean_speed, skating, contact;
  void add(const FeatureSet& candidate, const FeatureSet& reference, const std::vector<PositionClip>& world,
           const MotionSamples& real, const RealReference& ref, const ProtocolConfig& config, uint64_t seed) {
    fid.push_back(frechet_distance(candidate, reference));
    diversity.push_back(eval::diversity(candidate, config.diversity_pairs, seed));
    const DistributionDistance d = distribution_distance(motion_samples(world, ref.net.fps, ref.feet), real);
    speed.push_back(d.speed);
    acceleration.push_back(d.acceleration);
    mean_speed.push_back(d.mean_speed);
    const Skating s = foot_skating(world, ref.net.fps, ref.feet, ref.floor, config.contact_height);
    skating.push_back(s.contact_speed);
    contact.push_back(s.contact_fraction);
  }
  void fill(EvaluationResult& r) const {
    r.fid = summarize(fid);
    r.diversity = summarize(diversity);
    r.fid_values = fid;
    r.diversity_values = diversity;
    r.kinematics = {summarize(speed), summarize(acceleration), summarize(mean_speed), summarize(skating),
                    summarize(contact)};
  }
};

nlohmann::json interval_json(const Interval& i) { return {{"mean", i.mean}, {"ci95", i.half_width}, {"n", i.n}}; }

void check_config(const ProtocolConfig& c) {
  if (c.replications < 1 || c.samples < 2 || c.diversity_pairs < 1 || c.stride < 1 || c.batch < 1 ||
      c.rollouts < 0 || c.rollout_frames < 2 || !(c.contact_height > 0))
    throw InvalidArgument("evaluation: replications >= 1, samples >= 2, pairs >= 1, stride >= 1, batch >= 1, "
                          "rollouts >= 0, rollout frames >= 2 and contact height > 0 are required");
}

Seed seed_pose(const RealReference& ref, int clip, int start) {
  Seed s;
  s.kind = Seed::Kind::kPose;
  const Motion& m = ref.test_motions[clip];
  const int channels = m.skeleton.channel_count();
  s.pose.assign(m.frame(start), m.frame(start) + channels);
  if (start > 0) s.previous_pose.assign(m.frame(start - 1), m.frame(start - 1) + channels);
  return s;
}

}  // namespace

nlohmann::json to_json(const ProtocolConfig& c) {
  return {{"replications", c.replications}, {"samples", c.samples}, {"diversity_pairs", c.diversity_pairs},
          {"stride", c.stride},             {"seed", c.seed},       {"contact_height_m", c.contact_height},
          {"rollouts", c.rollouts},         {"rollout_frames", c.rollout_frames}};
}

RealReference build_reference(const FeatureNetwork& net, DatasetConfig data, const ProtocolConfig& config) {
  check_config(config);
  RealReference ref;
  ref.net = net.config();
  if (std::abs(data.fps - ref.net.fps) > 1e-9)
    throw InvalidArgument("evaluation: the data is at " + std::to_string(data.fps) + " fps, the evaluator's windows at " +
                          std::to_string(ref.net.fps) + " fps");
  data.mirror = false;
  const Dataset ds = Dataset::load(data);
  std::vector<std::string> names;
  for (const Joint& j : ds.layout.skeleton.joints) names.push_back(j.name);
  if (names != ref.net.joint_names)
    throw InvalidArgument("evaluation: the evaluator was trained on another skeleton (" +
                          std::to_string(ref.net.joint_names.size()) + " joints) than the data's release " +
                          data.release + " (" + std::to_string(names.size()) + " joints)");
  ref.feet = foot_joints_for(ds.layout.skeleton);
  ref.test_trials = ds.test_trials;
  ref.test_clips = position_clips(ds.layout, ds.test, data.fps, &ref.test_motions);
  ref.train_clips = position_clips(ds.layout, ds.train, data.fps);
  cut_windows(ref.test_clips, ref.net, config.stride, ref.test_windows, ref.test_starts);
  cut_windows(ref.train_clips, ref.net, config.stride, ref.train_windows, ref.train_starts);
  if (ref.test_windows.count() < 2) throw InvalidArgument("evaluation: fewer than 2 test windows");
  ref.test_features = net.features(ref.test_windows);
  std::vector<PositionClip> world;
  for (const auto& [c, s] : ref.test_starts) world.push_back(slice(ref.test_clips[c], s, ref.net.window));
  ref.test_samples = motion_samples(world, data.fps, ref.feet);
  ref.floor = floor_height(ref.test_samples);
  double speed = 0;
  size_t count = 0;
  for (const auto& joint : ref.test_samples.speed)
    for (float v : joint) {
      speed += v;
      ++count;
    }
  ref.limits.real_mean_speed = count ? speed / count : 0;
  for (const PositionClip& c : ref.test_clips)
    for (int t = 0; t < c.frames; ++t)
      for (int j = 1; j < c.joints; ++j) {
        const float* p = c.frame(t) + j * 3;
        const float* r = c.frame(t);
        ref.limits.real_max_extent =
            std::max(ref.limits.real_max_extent, std::sqrt(double(p[0] - r[0]) * (p[0] - r[0]) +
                                                           double(p[1] - r[1]) * (p[1] - r[1]) +
                                                           double(p[2] - r[2]) * (p[2] - r[2])));
      }
  return ref;
}

EvaluationResult evaluate_generator(const Generator& gen, StyleMode style, float noise_scale, const FeatureNetwork& net,
                                    const RealReference& ref, const ProtocolConfig& config, const ProgressFn& progress) {
  check_config(config);
  const ModelInfo& info = gen.info();
  if (std::abs(info.fps - ref.net.fps) > 1e-9)
    throw InvalidArgument("evaluation: model " + info.version + " runs at " + std::to_string(info.fps) +
                          " fps, the evaluator's windows are at " + std::to_string(ref.net.fps) + " fps");
  if (info.joint_names != ref.net.joint_names)
    throw InvalidArgument("evaluation: model " + info.version + "'s skeleton differs from the evaluator's");
  const auto t0 = Clock::now();
  const int W = ref.net.window, J = ref.net.joints;
  const int total_steps = config.replications + (config.rollouts > 0 ? 10 : 0);
  Replicate rep;
  for (int r = 0; r < config.replications; ++r) {
    std::mt19937_64 rng(derive(config.seed, 1, r));
    std::uniform_int_distribution<size_t> pick(0, ref.test_starts.size() - 1);
    std::vector<PositionClip> world(config.samples);
    for (int b0 = 0; b0 < config.samples; b0 += config.batch) {
      const int b1 = std::min(config.samples, b0 + config.batch);
      std::vector<SessionState> states;
      for (int i = b0; i < b1; ++i) {
        const auto& [clip, start] = ref.test_starts[pick(rng)];
        states.push_back(gen.start(seed_pose(ref, clip, start), derive(config.seed, 2 + r, i), noise_scale, style,
                                   OutputFormat::kPositions));
        world[i] = PositionClip{ref.test_clips[clip].trial, ref.test_clips[clip].label, W, J, {}};
        world[i].values.reserve(static_cast<size_t>(W) * J * 3);
        const std::vector<float> first = gen.output(states.back());
        world[i].values.insert(world[i].values.end(), first.begin(), first.end());
      }
      std::vector<SessionState*> ptrs;
      for (auto& s : states) ptrs.push_back(&s);
      std::vector<std::vector<float>> out;
      for (int t = 1; t < W; ++t) {
        gen.step(ptrs, out);
        for (int i = b0; i < b1; ++i) world[i].values.insert(world[i].values.end(), out[i - b0].begin(), out[i - b0].end());
      }
    }
    WindowSet windows;
    windows.length = W;
    for (const PositionClip& c : world) append_window(c, 0, ref.net.frame, -1, windows);
    rep.add(net.features(windows), ref.test_features, world, ref.test_samples, ref, config, derive(config.seed, 3, r));
    if (progress)
      progress({{"event", "progress"}, {"step", r + 1}, {"steps", total_steps}, {"fid", rep.fid.back()},
                {"diversity", rep.diversity.back()}});
  }
  EvaluationResult result;
  result.name = info.version;
  result.kind = "model";
  rep.fill(result);

  if (config.rollouts > 0) {
    const auto ts = Clock::now();
    std::mt19937_64 rng(derive(config.seed, 4));
    std::uniform_int_distribution<size_t> pick(0, ref.test_starts.size() - 1);
    std::vector<SessionState> states;
    std::vector<StabilityTracker> trackers;
    for (int i = 0; i < config.rollouts; ++i) {
      const auto& [clip, start] = ref.test_starts[pick(rng)];
      states.push_back(gen.start(seed_pose(ref, clip, start), derive(config.seed, 5, i), noise_scale, style,
                                 OutputFormat::kPositions));
      trackers.emplace_back(ref.limits, J, ref.net.fps);
      trackers.back().add(gen.output(states.back()).data());
    }
    std::vector<SessionState*> ptrs;
    for (auto& s : states) ptrs.push_back(&s);
    std::vector<std::vector<float>> out;
    for (int t = 1; t < config.rollout_frames; ++t) {
      gen.step(ptrs, out);
      for (int i = 0; i < config.rollouts; ++i) trackers[i].add(out[i].data());
      const int chunk = config.rollout_frames / 10;
      if (progress && chunk > 0 && t % chunk == 0)
        progress({{"event", "progress"}, {"step", config.replications + t / chunk}, {"steps", total_steps},
                  {"rollout_frame", t}});
    }
    StabilityResult& s = result.stability;
    result.has_stability = true;
    s.rollouts = config.rollouts;
    s.frames = config.rollout_frames;
    for (const StabilityTracker& tr : trackers) {
      const auto r = tr.result();
      s.non_finite += r.non_finite;
      s.exploded += r.exploded;
      s.frozen += r.frozen;
      s.max_extent = std::max(s.max_extent, r.max_extent);
      s.tail_speed_ratio += ref.limits.real_mean_speed > 0 ? r.tail_speed / ref.limits.real_mean_speed : 0;
    }
    s.tail_speed_ratio /= config.rollouts;
    s.seconds = seconds_since(ts);
  }
  result.details = {{"variant", info.variant},
                    {"style", style == StyleMode::kOnes ? "ones" : "current"},
                    {"noise_scale", noise_scale},
                    {"seconds", seconds_since(t0)}};
  return result;
}

std::vector<EvaluationResult> real_floor(const FeatureNetwork& net, const RealReference& ref,
                                         const ProtocolConfig& config, const ProgressFn& progress) {
  check_config(config);
  const int W = ref.net.window;
  if (ref.train_windows.count() < 2) throw InvalidArgument("real floor: fewer than 2 train windows");
  const FeatureSet train_features = net.features(ref.train_windows);
  // Test windows grouped by (trial, start): the resampling phases of one moment stay together.
  std::map<std::pair<std::string, int>, std::vector<int>> groups;
  for (size_t i = 0; i < ref.test_starts.size(); ++i) {
    const auto& [c, s] = ref.test_starts[i];
    groups[{ref.test_clips[c].trial, s}].push_back(static_cast<int>(i));
  }
  std::vector<std::vector<int>> group_list;
  for (auto& [key, members] : groups) group_list.push_back(members);
  if (group_list.size() < 4) throw InvalidArgument("real floor: fewer than 4 distinct test windows to split");

  Replicate train_vs_test, test_vs_test;
  for (int r = 0; r < config.replications; ++r) {
    std::mt19937_64 rng(derive(config.seed, 6, r));
    // train vs test: `samples` distinct train windows (all of them if fewer).
    std::vector<int> rows(ref.train_windows.count());
    for (size_t i = 0; i < rows.size(); ++i) rows[i] = static_cast<int>(i);
    std::shuffle(rows.begin(), rows.end(), rng);
    rows.resize(std::min<size_t>(rows.size(), config.samples));
    std::vector<PositionClip> world;
    for (int i : rows) world.push_back(slice(ref.train_clips[ref.train_starts[i].first], ref.train_starts[i].second, W));
    train_vs_test.add(select_rows(train_features, rows), ref.test_features, world, ref.test_samples, ref, config,
                      derive(config.seed, 7, r));
    // test vs test: disjoint halves.
    std::vector<int> order(group_list.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<int> a, b;
    for (size_t k = 0; k < order.size(); ++k)
      for (int i : group_list[order[k]]) (k < order.size() / 2 ? a : b).push_back(i);
    std::vector<PositionClip> world_a, world_b;
    for (int i : a) world_a.push_back(slice(ref.test_clips[ref.test_starts[i].first], ref.test_starts[i].second, W));
    for (int i : b) world_b.push_back(slice(ref.test_clips[ref.test_starts[i].first], ref.test_starts[i].second, W));
    test_vs_test.add(select_rows(ref.test_features, a), select_rows(ref.test_features, b), world_a,
                     motion_samples(world_b, ref.net.fps, ref.feet), ref, config, derive(config.seed, 8, r));
    if (progress) progress({{"event", "progress"}, {"step", r + 1}, {"steps", config.replications}});
  }
  std::vector<EvaluationResult> out(2);
  out[0].name = "real: train vs test";
  out[0].kind = "real";
  train_vs_test.fill(out[0]);
  out[0].details = {{"train_windows", ref.train_windows.count()}, {"test_windows", ref.test_windows.count()}};
  out[1].name = "real: test vs test";
  out[1].kind = "real";
  test_vs_test.fill(out[1]);
  out[1].details = {{"test_windows", ref.test_windows.count()}, {"halves_of_groups", group_list.size()}};
  return out;
}

nlohmann::json to_json(const EvaluationResult& r) {
  const KinematicResult& k = r.kinematics;
  nlohmann::json j = {{"name", r.name},
                      {"kind", r.kind},
                      {"fid", interval_json(r.fid)},
                      {"diversity", interval_json(r.diversity)},
                      {"fid_replications", r.fid_values},
                      {"diversity_replications", r.diversity_values},
                      {"speed_w1_mps", interval_json(k.speed_w1)},
                      {"acceleration_w1_mps2", interval_json(k.acceleration_w1)},
                      {"mean_joint_speed_mps", interval_json(k.mean_speed)},
                      {"foot_skating_mps", interval_json(k.skating)},
                      {"foot_contact_fraction", interval_json(k.contact_fraction)},
                      {"details", r.details}};
  if (r.has_stability) {
    const StabilityResult& s = r.stability;
    j["stability"] = {{"rollouts", s.rollouts},      {"frames", s.frames},
                      {"non_finite", s.non_finite},  {"exploded", s.exploded},
                      {"frozen", s.frozen},          {"tail_speed_ratio", s.tail_speed_ratio},
                      {"max_extent_m", s.max_extent}, {"seconds", s.seconds}};
  }
  return j;
}

ModelRecord read_model_record(const std::string& model_dir, const std::string& data_root) {
  const std::string path = (std::filesystem::path(model_dir) / "manifest.json").string();
  std::ifstream in(path);
  if (!in) throw NotFound("model: cannot open " + path);
  ModelRecord r;
  try {
    const nlohmann::json m = nlohmann::json::parse(in);
    from_json(m.at("config").at("data"), r.data);
    const nlohmann::json& c = m.at("config");
    r.summary = {{"variant", m.value("variant", "")}, {"training", m.value("training", nlohmann::json::object())}};
    r.summary["config"] = {{"train", c.value("train", nlohmann::json::object())},
                           {"model", c.value("model", nlohmann::json::object())}};
    r.summary["training"].erase("losses");
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(path + ": " + e.what());
  }
  if (!data_root.empty()) r.data.data_root = data_root;
  return r;
}

std::string markdown_table(const std::vector<EvaluationResult>& rows) {
  auto iv = [](const Interval& i, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f ± %.*f", digits, i.mean, digits, i.half_width);
    return std::string(buf);
  };
  std::string md =
      "| Model | FID ↓ | Diversity | Speed W1 (m/s) ↓ | Accel. W1 (m/s²) ↓ | Mean joint speed (m/s) | "
      "Foot skating (m/s) ↓ | Long rollouts: NaN / exploded / frozen | Tail speed / real |\n"
      "|---|---|---|---|---|---|---|---|---|\n";
  for (const EvaluationResult& r : rows) {
    const KinematicResult& k = r.kinematics;
    std::string stability = "n/a (real clips)", tail = "n/a";
    if (r.has_stability) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%d / %d / %d of %d × %d frames", r.stability.non_finite, r.stability.exploded,
                    r.stability.frozen, r.stability.rollouts, r.stability.frames);
      stability = buf;
      std::snprintf(buf, sizeof buf, "%.3g", r.stability.tail_speed_ratio);
      tail = buf;
    } else if (r.kind == "model") {
      stability = "not run";
    }
    md += "| " + r.name + " | " + iv(r.fid, 2) + " | " + iv(r.diversity, 2) + " | " + iv(k.speed_w1, 3) + " | " +
          iv(k.acceleration_w1, 2) + " | " + iv(k.mean_speed, 3) + " | " + iv(k.skating, 3) + " | " + stability +
          " | " + tail + " |\n";
  }
  return md;
}

}  // namespace motion::eval
