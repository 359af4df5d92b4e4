#include "model/eval/motion_report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include <fmt/format.h>

#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/eval/evaluation.h"
#include "model/eval/feature_network.h"
#include "model/eval/frechet.h"
#include "model/eval/kinematic_checks.h"
#include "model/eval/real_data.h"
#include "model/eval/variety.h"
#include "model/generate/generator.h"
#include "model/train/trainer.h"

namespace motion::eval {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kCrowdSize = 8;
const std::vector<float> kCrowdNoise = {0, 0.5, 1, 1.5};  // and the report's own noise

// NaN is not JSON: it is written as null and read back as NaN.
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

double percentile(std::vector<double> v, double p) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p / 100 * (v.size() - 1) + 0.5))];
}

// mean, median, min, max and every value of one metric over rollouts or clips (NaNs left out of
// the summary).
json summary(const std::vector<double>& v) {
  double s = 0, lo = kNaN, hi = kNaN;
  int n = 0;
  json values = json::array();
  for (double x : v) {
    values.push_back(num(x));
    if (!std::isfinite(x)) continue;
    s += x, ++n;
    lo = std::isfinite(lo) ? std::min(lo, x) : x;
    hi = std::isfinite(hi) ? std::max(hi, x) : x;
  }
  std::vector<double> finite;
  for (double x : v)
    if (std::isfinite(x)) finite.push_back(x);
  std::sort(finite.begin(), finite.end());
  const size_t m = finite.size() / 2;
  const double median = finite.empty() ? kNaN : finite.size() % 2 ? finite[m] : 0.5 * (finite[m - 1] + finite[m]);
  return {{"mean", num(n ? s / n : kNaN)}, {"median", num(median)}, {"min", num(lo)}, {"max", num(hi)},
          {"n", n}, {"values", values}};
}

json metric_summaries(const std::vector<MotionMetrics>& ms) {
  json out = json::object();
  for (const std::string& k : metric_names()) {
    std::vector<double> v;
    for (const MotionMetrics& m : ms) v.push_back(m.scalars.at(k));
    out[k] = summary(v);
  }
  return out;
}

// The real side: held-out trials (validation and test) as their files hold them for the floor,
// train trials the same way for the ground, seed clips of the evaluated split (features, one
// resampling phase per trial) and every phase of them for the feature network's reference.
struct Real {
  Dataset ds;
  Skeleton skeleton;
  BodyPoints points;
  Ground ground;
  std::map<std::string, std::vector<BodyTrack>> floor;         // by label
  std::map<std::string, std::vector<BodyTrack>> train_takes;   // by label, as the files hold them
  std::map<std::string, std::vector<std::string>> floor_trials, train_trials;  // of floor, train_takes
  std::map<std::string, std::string> group;                    // trial -> its subject or style (variety.h)
  std::map<std::string, std::vector<const FeatureClip*>> seeds;  // by label, the evaluated split
  std::vector<PositionClip> split_clips;                         // every phase, for FID windows
};

std::vector<Motion> motions_of(const Dataset& ds, const std::vector<const FeatureClip*>& clips) {
  std::vector<FeatureClip> copy;
  for (const FeatureClip* c : clips) copy.push_back(*c);
  std::vector<Motion> m;
  position_clips(ds.layout, copy, ds.config.fps, &m);
  return m;
}

std::vector<const FeatureClip*> phase0(const std::vector<FeatureClip>& clips) {
  std::vector<const FeatureClip*> out;
  for (const FeatureClip& c : clips)
    if (c.phase == 0) out.push_back(&c);
  return out;
}

// A trial as its file holds it (its subject's own skeleton, the capture's ground), at `fps`: the
// real motion a user compares generated motion with.
BodyTrack original_track(const Dataset& ds, const std::string& trial) {
  for (const IndexRow& row : ds.rows)
    if (row.trial == trial) return body_track(resample(read_trial(ds.config.data_root, row), ds.config.fps, 0));
  throw NotFound("evaluation: trial " + trial + " is not in the dataset");
}

Real load_real(DatasetConfig data, const std::string& split, const std::string& model_dir) {
  data.mirror = false;
  Real r{Dataset::load(data), {}, {}, {}, {}, {}, {}, {}, {}, {}, {}};
  const Dataset& ds = r.ds;
  if (split == "validation" && ds.validation.empty())
    throw InvalidArgument("model " + model_dir + " was trained without a validation split (its data has "
                          "validation_fraction 0 and no validation_subjects): evaluate it on --split test, once");
  r.skeleton = ds.layout.skeleton;
  r.points = body_points_for(r.skeleton);
  r.points.up_axis = ds.layout.up_axis;
  std::vector<BodyTrack> train;
  for (const std::string& trial : ds.train_trials) train.push_back(original_track(ds, trial));
  r.ground = estimate_ground(train, r.points);
  for (size_t i = 0; i < train.size(); ++i)
    for (const IndexRow& row : ds.rows)
      if (row.trial == ds.train_trials[i]) {
        r.train_takes[row.label].push_back(std::move(train[i]));
        r.train_trials[row.label].push_back(row.trial);
      }
  // Takes of one group are the "two takes of one performer" of the crowd's reference: a CMU
  // subject, a Bandai-Namco style (its takes name no performer).
  for (const IndexRow& row : ds.rows) r.group[row.trial] = row.style.empty() ? subject_of(row.trial) : row.style;
  for (const auto* trials : {&ds.validation_trials, &ds.test_trials})
    for (const std::string& trial : *trials)
      for (const IndexRow& row : ds.rows)
        if (row.trial == trial) {
          r.floor[row.label].push_back(original_track(ds, trial));
          r.floor_trials[row.label].push_back(trial);
        }
  // "train": in-sample seeds, for tuning what follows the network of a model that has no
  // validation split (docs/MODEL.md, "Foot locking"), never for reporting.
  const std::vector<FeatureClip>& seeds = split == "validation" ? ds.validation : split == "train" ? ds.train : ds.test;
  for (const FeatureClip* c : phase0(seeds)) r.seeds[c->label].push_back(c);
  r.split_clips = position_clips(ds.layout, seeds, data.fps);
  return r;
}

// Mean speed of the joints relative to the root, over the joints the freeze check averages.
double mean_joint_speed(const std::vector<BodyTrack>& tracks, const BodyPoints& bp) {
  double s = 0;
  long n = 0;
  for (const BodyTrack& tr : tracks)
    for (int t = 1; t < tr.frames; ++t)
      for (int j = 0; j < bp.joints; ++j)
        if (j != bp.root) s += body_speed(tr, t, j, bp.root), ++n;
  return n ? s / n : 0;
}

double max_extent(const std::vector<BodyTrack>& tracks, int joints) {
  double e = 0;
  for (const BodyTrack& tr : tracks)
    for (int t = 0; t < tr.frames; ++t)
      for (int j = 1; j < joints; ++j) {
        const float *p = tr.point(t, j), *r = tr.point(t, 0);
        e = std::max(e, std::sqrt(double(p[0] - r[0]) * (p[0] - r[0]) + double(p[1] - r[1]) * (p[1] - r[1]) +
                                  double(p[2] - r[2]) * (p[2] - r[2])));
      }
  return e;
}

struct Rollout {
  std::string label, trial;
  int frame = 0;
  BodyTrack served, raw, alone;  // with the filters; without the joint clamp; the network alone
  double filter_change = kNaN;   // median change the filters made / median joint motion
};

// Root-relative RMS over joints of a - b (points x 3 each, the first `joints` points).
double pose_rms(const float* a, const float* b, int joints, int root) {
  double s = 0;
  for (int j = 0; j < joints; ++j)
    for (int k = 0; k < 3; ++k) {
      const double d = (a[3 * j + k] - a[3 * root + k]) - (b[3 * j + k] - b[3 * root + k]);
      s += d * d;
    }
  return std::sqrt(s / joints);
}

// Sessions from `seeds` (rng seeds `rng`, one latent temperature), one batched step per frame;
// channel output -> FK with End Sites. With `network` (the same model without its filters),
// each step is also taken by it from a copy of the state, and `filter_change` receives each
// session's median change the filters made to the network's pose over its median joint motion
// between frames (both root-relative joint positions).
std::vector<BodyTrack> roll(const Generator& gen, const std::vector<Seed>& seeds, const std::vector<uint64_t>& rng,
                            float noise, int frames, const std::function<void(int)>& tick,
                            const Generator* network = nullptr, std::vector<double>* filter_change = nullptr) {
  BodyKinematics fk(parse_bvh(gen.info().bvh_hierarchy + "MOTION\nFrames: 0\nFrame Time: 0.0333333\n",
                              "model " + gen.info().version, gen.info().unit_metres).skeleton);
  const int joints = static_cast<int>(gen.info().joint_names.size()), P = fk.points();
  std::vector<SessionState> states;
  std::vector<BodyTrack> tracks;
  for (size_t i = 0; i < seeds.size(); ++i) {
    states.push_back(gen.start(seeds[i], rng[i], noise, gen.info().default_style, OutputFormat::kChannels));
    tracks.push_back(BodyTrack{gen.info().fps, frames, P, {}});
    tracks.back().values.reserve(static_cast<size_t>(frames) * P * 3);
    fk.append(gen.output(states.back()).data(), tracks.back().values);
  }
  std::vector<SessionState*> ptrs, copy_ptrs;
  for (auto& s : states) ptrs.push_back(&s);
  std::vector<SessionState> copies;
  std::vector<std::vector<double>> change(seeds.size()), motion(seeds.size());
  std::vector<std::vector<float>> out, net_out;
  std::vector<float> net_points;
  for (int t = 1; t < frames; ++t) {
    if (network) {
      copies = states;
      copy_ptrs.clear();
      for (auto& s : copies) s.shown.clear(), copy_ptrs.push_back(&s);  // the network's own pose, unsmoothed
      network->step(copy_ptrs, net_out);
    }
    gen.step(ptrs, out);
    for (size_t i = 0; i < seeds.size(); ++i) {
      fk.append(out[i].data(), tracks[i].values);
      if (!network) continue;
      net_points.clear();
      fk.append(net_out[i].data(), net_points);
      const float* now = tracks[i].point(t, 0);
      change[i].push_back(pose_rms(now, net_points.data(), joints, 0));
      motion[i].push_back(pose_rms(now, tracks[i].point(t - 1, 0), joints, 0));
    }
    tick(t);
  }
  if (filter_change)
    for (size_t i = 0; i < seeds.size(); ++i) filter_change->push_back(median_of(change[i]) / median_of(motion[i]));
  return tracks;
}

// The joints (the first `joints` points) of frames [start, start + length) as the feature network's clip.
PositionClip joint_clip(const float* frames, int points, int joints, int start, int length, const std::string& label) {
  PositionClip c{"", label, length, joints, {}};
  c.values.reserve(static_cast<size_t>(length) * joints * 3);
  for (int t = start; t < start + length; ++t) {
    const float* f = frames + static_cast<size_t>(t) * points * 3;
    c.values.insert(c.values.end(), f, f + joints * 3);
  }
  return c;
}

json distribution(const FeatureNetwork* net, const Real& real, const std::vector<Rollout>& rollouts,
                  const ReportConfig& c, int frames) {
  const int J = real.points.joints;
  std::vector<std::string> names;
  for (const Joint& j : real.skeleton.joints) names.push_back(j.name);
  if (!net) return {{"missing", "no feature network given"}};
  if (net->config().joint_names != names || std::abs(net->config().fps - real.ds.config.fps) > 1e-9)
    return {{"missing", "the feature network was trained on another skeleton or fps than this model's data"}};
  const FeatureNetworkConfig& nc = net->config();
  const int W = nc.window, span = static_cast<int>(std::lround(c.distribution_span_s * real.ds.config.fps));
  // The reference: the evaluated split's real windows; the floor: as many train windows against it.
  WindowSet reference;
  reference.length = W;
  std::vector<PositionClip> ref_clips;
  for (const PositionClip& pc : real.split_clips)
    for (int s : window_starts(pc.frames, W, c.distribution_stride)) {
      append_window(pc, s, nc.frame, -1, reference);
      ref_clips.push_back(joint_clip(pc.values.data(), pc.joints, J, s, std::min(W, pc.frames - s), ""));
    }
  const FeatureSet ref_features = net->features(reference);
  const FootJoints feet = foot_joints_for(real.skeleton);
  const MotionSamples ref_samples = motion_samples(ref_clips, nc.fps, feet);
  std::vector<double> points;
  for (double at : {0.0, 10.0, 60.0, 300.0})
    if (at * nc.fps <= frames) points.push_back(at);
  if (points.back() * nc.fps + 1 < frames) points.push_back((frames - 1) / nc.fps);
  json out = json::array();
  int last_count = 0;
  for (double at : points) {
    // Windows that start within the span before `at` (after it, for 0 s) and end inside the rollout.
    int a = static_cast<int>(std::lround(at * nc.fps)) - span, b = a + span;
    if (a < 0) a = 0, b = span;
    b = std::min(b, frames - W);
    WindowSet windows;
    windows.length = W;
    std::vector<PositionClip> clips;
    std::vector<std::string> labels;
    for (const Rollout& r : rollouts)
      for (int s = a; s <= b; s += c.distribution_stride) {
        clips.push_back(joint_clip(r.served.values.data(), r.served.points, J, s, W, r.label));
        append_window(clips.back(), 0, nc.frame, -1, windows);
        labels.push_back(r.label);
      }
    if (windows.count() < 2) continue;
    const FeatureSet f = net->features(windows);
    const std::vector<int> predicted = net->predict(windows);
    int match = 0;
    for (size_t i = 0; i < predicted.size(); ++i) match += nc.labels.at(predicted[i]) == labels[i];
    const DistributionDistance d = distribution_distance(motion_samples(clips, nc.fps, feet), ref_samples);
    out.push_back({{"at_s", at}, {"from_s", a / nc.fps}, {"to_s", (b + W) / nc.fps}, {"windows", windows.count()},
                   {"fid", frechet_distance(f, ref_features)}, {"speed_w1_mps", d.speed},
                   {"label_match", static_cast<double>(match) / predicted.size()}});
    last_count = windows.count();
  }
  // Floor: real train motion sampled the way the rollouts are: for each rollout, spans of the same
  // length in random train clips of its label, windows at the same stride, until there are as many
  // windows as the rollout gave at the last time point (as few and as correlated as those).
  const std::vector<PositionClip> train = position_clips(real.ds.layout, real.ds.train, real.ds.config.fps);
  std::mt19937_64 rng(c.seed);
  WindowSet floor_windows;
  floor_windows.length = W;
  const int per_rollout = last_count / std::max<int>(1, rollouts.size());
  for (const Rollout& r : rollouts) {
    std::vector<int> same;
    for (size_t i = 0; i < train.size(); ++i)
      if (train[i].label == r.label && train[i].frames >= W) same.push_back(static_cast<int>(i));
    for (int got = 0; !same.empty() && got < per_rollout;) {
      const PositionClip& clip = train[same[rng() % same.size()]];
      const int room = clip.frames - W - span;
      const int a = room > 0 ? static_cast<int>(rng() % (room + 1)) : 0;
      for (int s = a; s <= std::min(a + span, clip.frames - W) && got < per_rollout; s += c.distribution_stride, ++got)
        append_window(clip, s, nc.frame, -1, floor_windows);
    }
  }
  return {{"points", out},
          {"floor_fid", floor_windows.count() >= 2 ? num(frechet_distance(net->features(floor_windows), ref_features))
                                                   : json(nullptr)},
          {"floor_windows", floor_windows.count()},
          {"reference_windows", reference.count()},
          {"evaluator", net->manifest().value("version", "")}};
}

// Every frame's window of every train take: the pool novelty searches.
PoseWindows train_windows(const Real& real) {
  PoseWindows w;
  for (const auto& [label, takes] : real.train_takes)
    for (const BodyTrack& t : takes) w.append(pose_windows(t, real.points, real.ground, 0, 1));
  return w;
}

// The real variety reference of one label: every take of it (train and held out) grouped by
// subject.
RealVariety label_real_variety(const std::string& label, const Real& real, const PoseWindows& pool,
                               const VarietyOptions& o) {
  std::vector<std::pair<std::string, const BodyTrack*>> takes;
  std::vector<const BodyTrack*> held_out;
  if (const auto it = real.train_takes.find(label); it != real.train_takes.end())
    for (size_t i = 0; i < it->second.size(); ++i)
      takes.emplace_back(real.group.at(real.train_trials.at(label)[i]), &it->second[i]);
  const std::vector<BodyTrack>& floor = real.floor.at(label);
  for (size_t i = 0; i < floor.size(); ++i) {
    takes.emplace_back(real.group.at(real.floor_trials.at(label)[i]), &floor[i]);
    held_out.push_back(&floor[i]);
  }
  return real_variety(takes, held_out, pool, real.points, real.ground, o);
}

// Where a label's takes are too short for a reference (CMU runs last 1.1-1.5 s: no two windows
// 1 s apart, too few window starts to cover a stride), it takes the walk's; `borrowed` says so.
void borrow_short_references(std::map<std::string, RealVariety>& real, std::map<std::string, json>& borrowed) {
  const auto finite = [](const std::vector<double>& v) {
    return std::count_if(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  };
  const auto walk = real.find("walk");
  for (auto& [label, rv] : real) {
    if (walk == real.end() || label == "walk") continue;
    if (finite(rv.crowd) < 3) rv.crowd = walk->second.crowd, borrowed[label]["crowd_m"] = "walk";
    if (finite(rv.self_repeat) < 3) {
      rv.self_repeat = walk->second.self_repeat;
      rv.separation_used_s = walk->second.separation_used_s;
      rv.reach_s = walk->second.reach_s;
      borrowed[label]["self_repeat_m"] = "walk";
    }
  }
}

// The variety figures of one label (variety.h) beside the metrics of each rollout set.
void add_variety(json& per, const std::string& label, const Real& real, const PoseWindows& pool,
                 const std::vector<Rollout>& rollouts, const std::map<float, std::vector<BodyTrack>>& crowds,
                 const std::vector<BodyTrack>& alone_crowd, const RealVariety& rv, const json& borrowed,
                 const ReportConfig& c) {
  const VarietyOptions& o = c.variety_options;
  auto pointers = [](const std::vector<BodyTrack>& v) {
    std::vector<const BodyTrack*> p;
    for (const BodyTrack& t : v) p.push_back(&t);
    return p;
  };
  const double fps = real.ds.config.fps;
  const int first = static_cast<int>(std::lround(o.from_s * fps)), stride = static_cast<int>(std::lround(o.query_stride_s * fps));
  // As far apart as the real reference's takes reach (variety.h); separated as they were.
  const int separation =
      static_cast<int>(std::lround((rv.separation_used_s > 0 ? rv.separation_used_s : o.separation_s) * fps));
  const int reach = rv.reach_s > 0 ? static_cast<int>(std::lround(rv.reach_s * fps)) : -1;
  auto own = [&](BodyTrack Rollout::*which, json& into) {
    std::vector<double> repeat, novel;
    for (const Rollout& r : rollouts)
      if (r.label == label) {
        repeat.push_back(self_repeat(r.*which, real.points, real.ground, first, stride, separation, o.shape, reach));
        novel.push_back(novelty(r.*which, real.points, real.ground, first, stride, pool, o.shape));
      }
    into["self_repeat_m"] = summary(repeat);
    into["novelty_m"] = summary(novel);
  };
  own(&Rollout::served, per["generated"]);
  if (c.network_alone) {
    own(&Rollout::alone, per["alone"]);
    per["alone"]["crowd_m"] = summary(crowd_distances(pointers(alone_crowd), real.points, real.ground, o));
  }
  std::vector<double> change;
  for (const Rollout& r : rollouts)
    if (r.label == label) change.push_back(r.filter_change);
  per["generated"]["filter_change_ratio"] = summary(change);
  json by_noise = json::object();
  for (const auto& [noise, tracks] : crowds) {
    const std::vector<double> pairs = crowd_distances(pointers(tracks), real.points, real.ground, o);
    by_noise[fmt::format("{:g}", noise)] = median_of(pairs);
    if (noise == c.noise) per["generated"]["crowd_m"] = summary(pairs);
  }
  // Noise 0 and the report's noise from one seed and rng: the crowds' first sessions.
  const PoseWindows a = pose_windows(crowds.at(c.noise).front(), real.points, real.ground, first, stride, o.shape);
  const PoseWindows b = pose_windows(crowds.at(0.0f).front(), real.points, real.ground, first, 1, o.shape);
  per["generated"]["noise_gap_m"] = summary({median_of(nearest_window_distances(a, b))});
  per["real"]["crowd_m"] = summary(rv.crowd);
  per["real"]["self_repeat_m"] = summary(rv.self_repeat);
  per["real"]["novelty_m"] = summary(rv.novelty);
  // What crowd.png draws: 4 s of each crowd session's left-foot and pelvis heights, from 60 s on
  // (or the last 4 s): clones draw one line.
  const std::vector<BodyTrack>& crowd = crowds.at(c.noise);
  const int span = static_cast<int>(std::lround(4 * fps));
  const int from = std::max(0, std::min(static_cast<int>(std::lround(60 * fps)), crowd.front().frames - span));
  json foot = json::array(), pelvis = json::array();
  for (const BodyTrack& t : crowd) {
    json f = json::array(), h = json::array();
    for (int i = from; i < std::min(t.frames, from + span); ++i) {
      double low = INFINITY;
      for (int p : real.points.foot[0]) low = std::min(low, double(t.point(i, p)[real.points.up_axis]) - real.ground.height[p]);
      f.push_back(num(low));
      h.push_back(num(t.point(i, real.points.root)[real.points.up_axis] - real.ground.floor));
    }
    foot.push_back(f);
    pelvis.push_back(h);
  }
  per["variety"] = {{"crowd_by_noise_m", by_noise},
                    {"crowd_series", {{"from_s", from / fps}, {"fps", fps}, {"left_foot_m", foot}, {"pelvis_m", pelvis}}},
                    {"crowd_size", crowds.at(c.noise).size()},
                    {"real_self_repeat_separation_s", rv.separation_used_s},
                    {"real_self_repeat_reach_s", rv.reach_s},
                    {"real_same_group_pairs", rv.crowd.size()},
                    {"real_reference_borrowed_from", borrowed.is_null() ? json::object() : borrowed},
                    {"from_s", o.from_s}};
}

// Per-second means of each per-frame series, per rollout.
json time_series(const std::vector<Rollout>& rollouts, const Real& real) {
  json out = json::object();
  for (const Rollout& r : rollouts) {
    const auto series = frame_series(r.served, real.points, real.ground);
    const int per = std::max(1, static_cast<int>(std::lround(r.served.fps)));
    json one = {{"label", r.label}, {"trial", r.trial}};
    for (const auto& [name, v] : series) {
      json bins = json::array();
      for (size_t s = 0; s < v.size(); s += per) {
        double sum = 0;
        const size_t e = std::min(v.size(), s + per);
        for (size_t t = s; t < e; ++t) sum += v[t];
        bins.push_back(num(sum / (e - s)));
      }
      one[name] = bins;
    }
    out["rollouts"].push_back(one);
  }
  return out;
}

// The one-step loss on the evaluated split, measured with the trainer's own validation (the
// model's weights through a fine-tuning run that takes no step).
json one_step(const std::string& model_dir, const std::string& data_root, const std::string& split) {
  const auto trainer = Trainer::fine_tune(model_dir, [&](TrainConfig& c) {
    if (!data_root.empty()) c.data.data_root = data_root;
  });
  const json v = trainer->validate(split);
  return {{"loss", v.at("val_t")}, {"copy_baseline", v.at("copy_t")}, {"split", split}, {"pairs", v.at("test_pairs")}};
}

}  // namespace

void ReportConfig::validate() const {
  auto fail = [](const std::string& m) { throw InvalidArgument("report: " + m); };
  if (split != "validation" && split != "test" && split != "train")
    fail("split must be validation, test or train, got '" + split + "'");
  if (!(seconds >= 2 && seconds <= 3600)) fail("seconds must be in [2, 3600]");
  if (rollouts < 1 || rollouts > 1024) fail("rollouts must be in [1, 1024]");
  if (!(noise >= 0 && noise <= 10)) fail("noise must be in [0, 10]");
  if (!(distribution_span_s > 0) || distribution_stride < 1) fail("distribution span > 0 and stride >= 1 are required");
  if (!(variety_options.from_s >= 0)) fail("variety: from_s must be >= 0");
}

ReportConfig ReportConfig::quick() {
  ReportConfig c;
  c.seconds = 20;
  c.rollouts = 4;
  c.distribution_stride = 8;
  c.variety_options.from_s = 5;
  return c;
}

json build_report(const std::string& model_dir, const std::string& data_root, const FeatureNetwork* net,
                  const ReportConfig& c, const ProgressFn& progress) {
  c.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const ModelRecord record = read_model_record(model_dir, data_root);
  std::ifstream manifest_in((std::filesystem::path(model_dir) / "manifest.json").string());
  const json manifest = json::parse(manifest_in);  // read_model_record has checked it parses
  const Real real = load_real(record.data, c.split, model_dir);
  const auto served = load_engine(c.engine, model_dir, 1, true, c.filters);
  const ModelInfo& info = served->info();
  if (info.joint_names != std::vector<std::string>(real.points.names.begin(), real.points.names.begin() + real.points.joints))
    throw InvalidArgument("model " + model_dir + ": its skeleton differs from its data's");
  const int frames = static_cast<int>(std::lround(c.seconds * info.fps));

  // Seeds: rollouts spread evenly over the labels, cycling over each label's clips of the split
  // and, on later rounds, over later frames of them.
  std::vector<std::string> labels;
  for (const auto& [label, clips] : real.seeds)
    if (c.labels.empty() || std::count(c.labels.begin(), c.labels.end(), label)) labels.push_back(label);
  for (const std::string& label : c.labels)
    if (!real.seeds.count(label))
      throw InvalidArgument("report: label '" + label + "' has no seed clip in the " + c.split + " split of model " +
                            model_dir);
  std::vector<Rollout> rollouts;
  std::vector<Seed> seeds;
  for (int i = 0; i < c.rollouts; ++i) {
    const std::string& label = labels[i % labels.size()];
    const auto& clips = real.seeds.at(label);
    const int k = i / static_cast<int>(labels.size());
    const FeatureClip* clip = clips[k % clips.size()];
    const Motion m = motions_of(real.ds, {clip}).front();
    const int frame = std::min(m.frames - 1, 1 + 10 * (k / static_cast<int>(clips.size())));
    Seed s;
    s.kind = Seed::Kind::kPose;
    const int ch = m.skeleton.channel_count();
    s.pose.assign(m.frame(frame), m.frame(frame) + ch);
    if (frame > 0) s.previous_pose.assign(m.frame(frame - 1), m.frame(frame - 1) + ch);
    seeds.push_back(std::move(s));
    rollouts.push_back({label, clip->trial, frame, {}, {}, {}, kNaN});
  }
  // Passes: served (the network stepped beside it), raw, alone; then per label the crowds at each
  // noise level and the network's own crowd.
  // Variety needs windows past from_s to compare (2 s of them); shorter rollouts report why not,
  // and a gate's variety bars then fail as unmeasured.
  const bool variety = c.variety && c.seconds >= c.variety_options.from_s + 2;
  std::vector<float> crowd_noise = kCrowdNoise;
  if (!std::count(crowd_noise.begin(), crowd_noise.end(), c.noise)) crowd_noise.push_back(c.noise);
  const int crowd_passes = static_cast<int>(crowd_noise.size()) + c.network_alone;
  const int passes = 1 + c.raw + c.network_alone + (variety ? static_cast<int>(labels.size()) * crowd_passes : 0);
  const int every = std::max(1, frames / 50);
  int pass = 0;
  auto tick = [&]() {
    const int p = pass++;
    return [&, p](int t) {
      if (progress && t % every == 0)
        progress({{"event", "progress"}, {"step", p * frames + t}, {"steps", passes * frames}, {"frame", t}});
    };
  };
  std::vector<uint64_t> rng;
  for (size_t i = 0; i < seeds.size(); ++i) rng.push_back(c.seed * 1000003 + i + 1);
  // The network alone: no filters, the joint clamp on (not `raw`, which is the clamp off).
  const bool measure_filters = c.filters && variety;
  const auto alone = c.network_alone || measure_filters ? load_engine(c.engine, model_dir, 1, true, false) : nullptr;
  std::vector<double> filter_change;
  std::vector<BodyTrack> tracks = roll(*served, seeds, rng, c.noise, frames, tick(),
                                       measure_filters ? alone.get() : nullptr, &filter_change);
  for (size_t i = 0; i < seeds.size(); ++i) {
    rollouts[i].served = std::move(tracks[i]);
    if (i < filter_change.size()) rollouts[i].filter_change = filter_change[i];
  }
  if (c.raw) {
    tracks = roll(*load_engine(c.engine, model_dir, 1, false, c.filters), seeds, rng, c.noise, frames, tick());
    for (size_t i = 0; i < seeds.size(); ++i) rollouts[i].raw = std::move(tracks[i]);
  }
  if (c.network_alone) {
    tracks = roll(*alone, seeds, rng, c.noise, frames, tick());
    for (size_t i = 0; i < seeds.size(); ++i) rollouts[i].alone = std::move(tracks[i]);
  }
  // Crowds: kCrowdSize sessions from one seed pose per label (the label's first rollout seed),
  // rng seeds 100, 101, ..., at each noise level; and the network alone's at the report's noise.
  std::map<std::string, std::map<float, std::vector<BodyTrack>>> crowds;
  std::map<std::string, std::vector<BodyTrack>> alone_crowds;
  if (variety)
    for (const std::string& label : labels) {
      size_t first = 0;
      while (rollouts[first].label != label) ++first;
      const std::vector<Seed> same(kCrowdSize, seeds[first]);
      std::vector<uint64_t> crowd_rng;
      for (int i = 0; i < kCrowdSize; ++i) crowd_rng.push_back(100 + i);
      for (float noise : crowd_noise) crowds[label][noise] = roll(*served, same, crowd_rng, noise, frames, tick());
      if (c.network_alone) alone_crowds[label] = roll(*alone, same, crowd_rng, c.noise, frames, tick());
    }

  std::map<std::string, RealVariety> real_variety_of;
  std::map<std::string, json> borrowed;
  const PoseWindows pool = variety ? train_windows(real) : PoseWindows{};
  if (variety) {
    for (const std::string& label : labels)
      real_variety_of[label] = label_real_variety(label, real, pool, c.variety_options);
    borrow_short_references(real_variety_of, borrowed);
  }
  json per_label = json::object();
  const std::vector<std::string> posture_keys = {"hand_shoulder_m", "lean_deg", "hip_height_m"};
  for (const std::string& label : labels) {
    MetricOptions o = c.metrics;
    const std::vector<BodyTrack>& floor = real.floor.at(label);
    o.real_joint_speed = mean_joint_speed(floor, real.points);
    o.real_max_extent = max_extent(floor, real.points.joints);
    std::vector<MotionMetrics> gen, raw, alone, ref;
    for (const Rollout& r : rollouts)
      if (r.label == label) {
        gen.push_back(measure(r.served, real.points, real.ground, o));
        if (c.raw) raw.push_back(measure(r.raw, real.points, real.ground, o));
        if (c.network_alone) alone.push_back(measure(r.alone, real.points, real.ground, o));
      }
    for (const BodyTrack& tr : floor) ref.push_back(measure(tr, real.points, real.ground, o));
    json range = json::object();
    std::map<std::string, std::vector<double>> frames_of;
    for (const BodyTrack& tr : floor)
      for (const auto& [k, v] : frame_series(tr, real.points, real.ground)) frames_of[k].insert(frames_of[k].end(), v.begin(), v.end());
    for (const auto& [k, v] : frames_of) range[k] = {num(percentile(v, 5)), num(percentile(v, 95))};
    const auto posture_windows = [&](const std::vector<MotionMetrics>& set) {
      json windows = json::array();
      for (size_t w = 0; !set.empty() && w < set.front().posture.size(); ++w) {
        const PostureWindow& pw = set.front().posture[w];
        json entry = {{"name", pw.name}, {"start_s", pw.start_s}, {"end_s", pw.end_s}};
        for (const std::string& k : posture_keys) {
          std::vector<double> v;
          for (const MotionMetrics& m : set) v.push_back(w < m.posture.size() ? m.posture[w].values.at(k) : kNaN);
          entry[k] = summary(v);
        }
        windows.push_back(entry);
      }
      return windows;
    };
    json seeds_json = json::array();
    for (const Rollout& r : rollouts)
      if (r.label == label) seeds_json.push_back({{"trial", r.trial}, {"frame", r.frame}});
    per_label[label] = {{"generated", metric_summaries(gen)},
                        {"real", metric_summaries(ref)},
                        {"real_clips", ref.size()},
                        {"real_range", range},
                        {"real_joint_speed_mps", o.real_joint_speed},
                        {"real_max_extent_m", o.real_max_extent},
                        {"posture_windows", posture_windows(gen)},
                        {"seeds", seeds_json}};
    if (c.raw) per_label[label]["raw"] = metric_summaries(raw);
    if (c.network_alone) {
      per_label[label]["alone"] = metric_summaries(alone);
      per_label[label]["alone_posture_windows"] = posture_windows(alone);
    }
    if (variety)
      add_variety(per_label[label], label, real, pool, rollouts, crowds[label], alone_crowds[label],
                  real_variety_of[label], borrowed[label], c);
  }
  json report = {
      {"model", model_dir},
      {"filters", c.filters ? manifest.at("config").value("filters", json::object()) : json("off")},
      {"version", info.version},
      {"variant", info.variant},
      {"engine", engine_name(c.engine)},
      {"split", c.split},
      {"seconds", c.seconds},
      {"fps", info.fps},
      {"frames", frames},
      {"rollouts", c.rollouts},
      {"noise", c.noise},
      {"seed", c.seed},
      {"labels", labels},
      {"data", {{"release", record.data.release}, {"validation_trials", real.ds.validation_trials},
                {"test_trials", real.ds.test_trials}, {"ground_floor_m", real.ground.floor}}},
      {"options", {{"contact_height_m", c.metrics.contact_height}, {"contact_speed_mps", c.metrics.contact_speed},
                   {"path_window_s", c.metrics.path_window_s}, {"gait_window_s", c.metrics.gait_window_s},
                   {"anti_phase_deg", c.metrics.anti_phase_deg}, {"freeze_ratio", c.metrics.freeze_ratio}}},
      {"per_label", per_label},
      {"distribution", distribution(net, real, rollouts, c, frames)},
      {"time_series", time_series(rollouts, real)},
      {"one_step", one_step(model_dir, data_root, c.split)},
      {"chosen_on", manifest.value("chosen_on", "unrecorded")},
  };
  if (c.variety && !variety)
    report["variety_missing"] = fmt::format("rollouts of {:g} s leave no 2 s of windows past {:g} s to compare",
                                            c.seconds, c.variety_options.from_s);
  report["seconds_taken"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

}  // namespace motion::eval
