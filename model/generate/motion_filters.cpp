#include "model/generate/motion_filters.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "model/data/error.h"
#include "model/data/features.h"

namespace motion {

void FilterConfig::validate() const {
  auto fail = [](const std::string& m) { throw InvalidArgument("filters: " + m); };
  if (!(output_smoothing >= 0 && output_smoothing < 1))
    fail(fmt::format("output_smoothing {} out of range [0, 1)", output_smoothing));
  if (!(smoothing >= 0 && smoothing < 1)) fail(fmt::format("smoothing {} out of range [0, 1)", smoothing));
  if (!(projection >= 0 && projection <= 1)) fail(fmt::format("projection {} out of range [0, 1]", projection));
  if (!(velocity_weight >= 0 && velocity_weight <= 100))
    fail(fmt::format("velocity_weight {} out of range [0, 100]", velocity_weight));
  if (projection_rank < 1 || projection_rank > 256)
    fail(fmt::format("projection_rank {} out of range [1, 256]", projection_rank));
  if (projection_stride < 1 || projection_stride > 64)
    fail(fmt::format("projection_stride {} out of range [1, 64]", projection_stride));
  if (projection_interval < 0 || projection_interval > 3600)
    fail(fmt::format("projection_interval {} out of range [0, 3600]", projection_interval));
  if (!(heading_seconds >= 0 && heading_seconds <= 3600))
    fail(fmt::format("heading_seconds {} out of range [0, 3600]", heading_seconds));
  if (!(foot_lock_halflife >= 0 && foot_lock_halflife <= 10))
    fail(fmt::format("foot_lock_halflife {} out of range [0, 10]", foot_lock_halflife));
  if (!(contact_height > 0 && contact_height <= 1))
    fail(fmt::format("contact_height {} out of range (0, 1]", contact_height));
  if (!(contact_speed > 0 && contact_speed <= 10))
    fail(fmt::format("contact_speed {} out of range (0, 10]", contact_speed));
}

void to_json(nlohmann::json& j, const FilterConfig& c) {
  j = {{"smoothing", c.smoothing},
       {"output_smoothing", c.output_smoothing},
       {"projection", c.projection},
       {"velocity_weight", c.velocity_weight},
       {"projection_rank", c.projection_rank},
       {"projection_stride", c.projection_stride},
       {"projection_interval", c.projection_interval},
       {"heading_seconds", c.heading_seconds},
       {"foot_lock_halflife", c.foot_lock_halflife},
       {"contact_height", c.contact_height},
       {"contact_speed", c.contact_speed}};
}

void from_json(const nlohmann::json& j, FilterConfig& c) {
  auto get = [&](const char* key, auto& field) {
    if (j.contains(key)) j.at(key).get_to(field);
  };
  get("smoothing", c.smoothing);
  get("output_smoothing", c.output_smoothing);
  get("projection", c.projection);
  get("velocity_weight", c.velocity_weight);
  get("projection_rank", c.projection_rank);
  get("projection_stride", c.projection_stride);
  get("projection_interval", c.projection_interval);
  get("heading_seconds", c.heading_seconds);
  get("foot_lock_halflife", c.foot_lock_halflife);
  get("contact_height", c.contact_height);
  get("contact_speed", c.contact_speed);
}

std::vector<NativeTensor> encode_pose_database(const PoseDatabase& db) {
  const int64_t M = db.channels.size(), K = db.rank(), N = db.frames();
  std::vector<float> channels(db.channels.begin(), db.channels.end());
  std::vector<NativeTensor> tensors = {{"channels", {M}, channels},
                                       {"mean", {2 * M}, db.mean},
                                       {"basis", {K, 2 * M}, db.basis},
                                       {"keys", {N, K}, db.keys},
                                       {"poses", {N, M}, db.poses},
                                       {"next", {N, M}, db.next}};
  if (!db.clip.empty()) tensors.push_back({"clip", {N}, std::vector<float>(db.clip.begin(), db.clip.end())});
  return tensors;
}

PoseDatabase decode_pose_database(const std::vector<NativeTensor>& tensors, int feature_dim,
                                  const std::string& where) {
  auto find_optional = [&](const std::string& name, size_t rank) -> const NativeTensor* {
    for (const NativeTensor& t : tensors)
      if (t.name == name) {
        if (t.shape.size() != rank)
          throw ParseError(fmt::format("{}: tensor '{}' has {} dimensions, expected {}", where, name,
                                       t.shape.size(), rank));
        return &t;
      }
    return nullptr;
  };
  auto find = [&](const std::string& name, size_t rank) -> const NativeTensor& {
    if (const NativeTensor* t = find_optional(name, rank)) return *t;
    throw ParseError(where + ": no tensor '" + name + "'");
  };
  const NativeTensor &channels = find("channels", 1), &mean = find("mean", 1),
                     &basis = find("basis", 2), &keys = find("keys", 2), &poses = find("poses", 2),
                     &next = find("next", 2);
  const int64_t M = channels.shape[0], K = basis.shape[0], N = keys.shape[0];
  if (M < 1 || mean.shape[0] != 2 * M || basis.shape[1] != 2 * M || keys.shape[1] != K ||
      poses.shape != next.shape || poses.shape[0] != N || poses.shape[1] != M || N < 1 || K < 1)
    throw ParseError(fmt::format("{}: inconsistent shapes (channels {}, mean {}, basis {}x{}, keys "
                                 "{}x{}, poses {}x{})", where, M, mean.shape[0], basis.shape[0],
                                 basis.shape[1], keys.shape[0], keys.shape[1], poses.shape[0],
                                 poses.shape[1]));
  PoseDatabase db;
  for (float c : channels.values) {
    if (!(c >= 0 && c < feature_dim) || c != std::floor(c))
      throw ParseError(fmt::format("{}: channel {} is not a feature index below {}", where, c, feature_dim));
    db.channels.push_back(static_cast<int>(c));
  }
  db.mean = mean.values;
  db.basis = basis.values;
  db.keys = keys.values;
  db.poses = poses.values;
  db.next = next.values;
  if (const NativeTensor* clip = find_optional("clip", 1)) {
    if (clip->shape[0] != N)
      throw ParseError(fmt::format("{}: tensor 'clip' has {} frames, the keys {}", where, clip->shape[0], N));
    for (float c : clip->values) {
      if (!(c >= 0 && c < 1e7f) || c != std::floor(c))
        throw ParseError(fmt::format("{}: clip number {} is not a whole number in [0, 1e7)", where, c));
      db.clip.push_back(static_cast<int>(c));
    }
  }
  return db;
}

MotionFilters::MotionFilters(FilterConfig config, PoseDatabase db, double fps)
    : config_(config), db_(std::move(db)) {
  config_.validate();
  if (config_.projection > 0 && db_.frames() == 0)
    throw InvalidArgument("filters: projection is on but the model has no pose database (" +
                          std::string(kPoseDatabaseFile) + ")");
  if (config_.heading_seconds > 0) turn_rate_ = 1.0 / std::max(1.0, config_.heading_seconds * fps);
  const size_t N = db_.frames(), K = db_.rank();
  if (config_.projection > 0 && config_.projection_interval > 1) {
    if (db_.clip.empty())
      throw InvalidArgument(std::string("filters: projection_interval needs the clip of each frame in ") +
                            kPoseDatabaseFile + ", which this model's has not; rebuild it with "
                            "`motion-train export DIR --filters CONFIG`");
    std::vector<int> after(N, 0);  // stored frames after each frame in its clip
    for (size_t f = N - 1; f-- > 0;)
      if (db_.clip[f + 1] == db_.clip[f]) after[f] = after[f + 1] + 1;
    const int need = (config_.projection_interval + config_.projection_stride - 1) / config_.projection_stride;
    std::vector<float> keys;
    for (size_t f = 0; f < N; ++f)
      if (after[f] >= need) {
        searched_.push_back(static_cast<uint32_t>(f));
        keys.insert(keys.end(), db_.keys.begin() + f * K, db_.keys.begin() + (f + 1) * K);
      }
    if (searched_.empty())
      throw InvalidArgument(fmt::format("filters: projection_interval {} is longer than every clip of the pose "
                                        "database (the longest follows for {} frames)", config_.projection_interval,
                                        *std::max_element(after.begin(), after.end()) * config_.projection_stride));
    search_ = PoseSearch(db_.basis, keys, K);
  } else {
    search_ = PoseSearch(db_.basis, db_.keys, K);
  }
}

size_t MotionFilters::nearest(const float* pose, const float* previous) const {
  const size_t M = db_.channels.size();
  thread_local std::vector<float> key;
  key.resize(2 * M);
  const float w = static_cast<float>(config_.velocity_weight);
  for (size_t m = 0; m < M; ++m) {
    const int c = db_.channels[m];
    key[m] = pose[c] - db_.mean[m];
    key[M + m] = w * (pose[c] - previous[c]) - db_.mean[M + m];
  }
  const size_t found = search_.nearest(key.data());
  return searched_.empty() ? found : searched_[found];
}

void MotionFilters::show(const std::vector<float>& pose, std::vector<float>& shown) const {
  if (config_.output_smoothing <= 0) return;
  if (shown.size() != pose.size()) {
    shown = pose;
    return;
  }
  const float keep = static_cast<float>(config_.output_smoothing);
  for (size_t d = 0; d < pose.size(); ++d) shown[d] += (1 - keep) * (pose[d] - shown[d]);
}

void MotionFilters::project(const float* before, const float* cur, float* next,
                            ProjectorState& followed) const {
  const size_t M = db_.channels.size();
  const int64_t N = static_cast<int64_t>(db_.frames()), stride = config_.projection_stride;
  // A state that follows nothing of this database (new, or from another model) searches.
  bool search = config_.projection_interval == 0 || followed.frame < 0 || followed.frame >= N ||
                followed.offset >= stride || followed.age + 1 >= config_.projection_interval;
  if (!search) {
    // One output frame on from the followed frame's time, into the next stored frame of its clip
    // once `stride` frames have passed.
    ++followed.age;
    if (++followed.offset == stride) followed = {followed.frame + 1, 0, followed.age};
    const int64_t f = followed.frame;
    // Between two stored frames the target interpolates toward the one after: it must exist.
    const bool continues = followed.offset == 0 ? f < N && db_.clip[f] == db_.clip[f - 1]
                                                : f + 1 < N && db_.clip[f + 1] == db_.clip[f];
    search = !continues;
  }
  if (search) followed = {static_cast<int64_t>(nearest(cur, before)), 0, 0};
  // The real frame after the followed frame's time + offset: its successor (offset 0), else
  // between that successor (time + 1) and the next stored frame (time + stride).
  const float* after = db_.next.data() + followed.frame * M;
  const float* later = followed.offset ? db_.poses.data() + (followed.frame + 1) * M : after;
  const float a = followed.offset ? static_cast<float>(followed.offset) / static_cast<float>(stride - 1) : 0.0f;
  const float pull = static_cast<float>(config_.projection);
  for (size_t m = 0; m < M; ++m) {
    float& v = next[db_.channels[m]];
    const float target = after[m] + a * (later[m] - after[m]);
    v += pull * (target - v);
  }
}

void MotionFilters::apply(const float* before, const float* cur, float* next, double& turn_mean,
                          ProjectorState& followed, const Normalizer& normalizer) const {
  const size_t D = normalizer.mean.size();
  if (config_.smoothing > 0) {
    const float keep = static_cast<float>(config_.smoothing);
    for (size_t d = 0; d < D; ++d)
      next[d] = cur[d] + (1 - keep) * (next[d] - cur[d]) + keep * (cur[d] - before[d]);
  }
  if (config_.projection > 0) project(before, cur, next, followed);
  if (config_.heading_seconds > 0) {
    const size_t h = FeatureLayout::kHeadingChange;
    const double turn = normalizer.denormalized(h, next[h]);
    turn_mean += turn_rate_ * (turn - turn_mean);
    if (!normalizer.constant[h])
      next[h] = static_cast<float>((turn - turn_mean - normalizer.mean[h]) / normalizer.std[h]);
  }
}

}  // namespace motion
