// The dataset: index rows -> motions -> per-phase feature clips, split by trial.
#include "model/data/dataset.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "model/data/error.h"

namespace motion {
namespace {

// Fisher-Yates with an explicit modulo: std::shuffle's output differs between standard libraries.
void shuffle(std::vector<std::string>& v, std::mt19937_64& rng) {
  for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng() % i]);
}

enum class Split { kTrain, kValidation, kTest };

// round(fraction * n) trials, at least one when the fraction is positive and n >= 2, at most `most`.
int share(double fraction, int n, int most) {
  int k = static_cast<int>(std::lround(fraction * n));
  if (fraction > 0 && n >= 2) k = std::max(k, 1);
  return std::max(0, std::min(k, most));
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

}  // namespace

Dataset Dataset::load(const DatasetConfig& config) {
  if (!(config.fps > 0)) throw InvalidArgument("dataset: fps must be positive");
  if (!(config.test_fraction >= 0 && config.test_fraction < 1)) throw InvalidArgument("dataset: test_fraction must be in [0, 1)");
  if (!(config.validation_fraction >= 0 && config.test_fraction + config.validation_fraction < 1))
    throw InvalidArgument("dataset: validation_fraction must be >= 0 and test_fraction + validation_fraction < 1");
  if (config.window < 1) throw InvalidArgument("dataset: window must be >= 1");
  Dataset ds;
  ds.config = config;
  const std::string index = config.index_path.empty() ? config.data_root + "/index.tsv" : config.index_path;
  const std::set<std::string> labels(config.labels.begin(), config.labels.end()),
      excluded(config.exclude_subjects.begin(), config.exclude_subjects.end());
  std::set<std::string> releases;
  for (IndexRow& r : read_index(index)) {
    releases.insert(r.release);
    if (r.release == config.release && (labels.empty() || labels.count(r.label)) && !excluded.count(subject_of(r.trial)))
      ds.rows.push_back(std::move(r));
  }
  if (ds.rows.empty())
    throw NotFound(index + ": no trials with release '" + config.release + "' and labels '" + join(config.labels) +
                   "' (its releases: " + join({releases.begin(), releases.end()}) + ")");
  std::sort(ds.rows.begin(), ds.rows.end(), [](const IndexRow& a, const IndexRow& b) { return a.trial < b.trial; });

  // Split by trial, stratified by label; held-out subjects first.
  const std::set<std::string> test_subjects(config.test_subjects.begin(), config.test_subjects.end()),
      validation_subjects(config.validation_subjects.begin(), config.validation_subjects.end());
  std::map<std::string, Split> split_of;
  std::map<std::string, std::vector<std::string>> by_label;
  for (const IndexRow& r : ds.rows) {
    const std::string subject = subject_of(r.trial);
    if (test_subjects.count(subject)) split_of[r.trial] = Split::kTest;
    else if (validation_subjects.count(subject)) split_of[r.trial] = Split::kValidation;
    else by_label[r.label].push_back(r.trial);
  }
  std::mt19937_64 rng(config.split_seed);
  for (auto& [label, trials] : by_label) {
    shuffle(trials, rng);
    const int n = static_cast<int>(trials.size());
    const int k = share(config.test_fraction, n, n - 1);
    const int v = share(config.validation_fraction, n, n - 1 - k);
    for (int i = 0; i < n; ++i) split_of[trials[i]] = i < k ? Split::kTest : i < k + v ? Split::kValidation : Split::kTrain;
  }

  for (const IndexRow& r : ds.rows) {
    const Motion m = read_trial(config.data_root, r);
    if (ds.layout.names.empty()) {
      ds.layout = FeatureLayout::for_skeleton(m.skeleton, parse_rotation_format(config.rotation));
      if (config.mirror && !mirror_keeps_rig(m.skeleton))
        throw InvalidArgument("dataset: mirror is on, but " + config.data_root + "/" + r.file +
                              "'s rig is not its own mirror image (its bones do not keep their direction under "
                              "x -> -x), so mirrored clips would not fit its skeleton");
    }
    if (!same_layout(ds.layout.skeleton, m.skeleton))
      throw ParseError(config.data_root + "/" + r.file + ": its skeleton differs from " + ds.rows[0].file +
                       " (joints or channels); a dataset needs one skeleton");
    const Split which = split_of.at(r.trial);
    (which == Split::kTest ? ds.test_trials : which == Split::kValidation ? ds.validation_trials : ds.train_trials)
        .push_back(r.trial);
    std::vector<FeatureClip>& split = which == Split::kTest ? ds.test : which == Split::kValidation ? ds.validation : ds.train;
    const int variants = (config.mirror && which == Split::kTrain) ? 2 : 1;
    for (int mv = 0; mv < variants; ++mv) {
      const Motion src = mv ? mirror(m) : m;
      const int phases = resample_phases(src, config.fps);
      for (int p = 0; p < phases; ++p) {
        FeatureClip c = to_features(ds.layout, resample(src, config.fps, p));
        if (c.frames < 2) continue;
        c.trial = r.trial;
        c.label = r.label;
        c.style = r.style;
        c.phase = p;
        c.mirrored = mv == 1;
        split.push_back(std::move(c));
      }
    }
  }
  if (ds.train.empty()) throw InvalidArgument("dataset: the train split has no clip of two or more frames");
  ds.normalizer = Normalizer::fit(ds.train, config.std_floor);
  return ds;
}

size_t Dataset::Pairs::count() const { return dim ? cur.size() / dim : 0; }

Dataset::Pairs Dataset::pairs(const std::vector<FeatureClip>& split) const {
  Pairs p;
  p.dim = layout.dim();
  size_t n = 0;
  for (const FeatureClip& c : split) n += c.frames > 1 ? c.frames - 1 : 0;
  for (auto* v : {&p.prev, &p.cur, &p.next}) v->reserve(n * p.dim);
  for (const FeatureClip& c : split) {
    for (int t = 0; t + 1 < c.frames; ++t) {
      const float* prev = c.frame(t > 0 ? t - 1 : 0);
      p.prev.insert(p.prev.end(), prev, prev + p.dim);
      p.cur.insert(p.cur.end(), c.frame(t), c.frame(t) + p.dim);
      p.next.insert(p.next.end(), c.frame(t + 1), c.frame(t + 1) + p.dim);
    }
  }
  normalizer.normalize(p.prev);
  normalizer.normalize(p.cur);
  normalizer.normalize(p.next);
  return p;
}

std::vector<FeatureClip> Dataset::windows(const std::vector<FeatureClip>& split, int stride) const {
  if (stride < 1) throw InvalidArgument("windows: stride must be >= 1");
  const int w = config.window;
  std::vector<FeatureClip> out;
  for (const FeatureClip& c : split) {
    if (c.frames == 0) continue;
    for (int start = 0; start == 0 || start + w <= c.frames; start += stride) {
      FeatureClip win{c.trial, c.label, c.dim, w, {}, c.phase, c.mirrored, c.style};
      win.values.reserve(static_cast<size_t>(w) * c.dim);
      for (int t = 0; t < w; ++t) {
        const float* x = c.frame(std::min(start + t, c.frames - 1));
        win.values.insert(win.values.end(), x, x + c.dim);
      }
      out.push_back(std::move(win));
    }
  }
  return out;
}

}  // namespace motion
