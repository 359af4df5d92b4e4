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
  get("heading_seconds", c.heading_seconds);
  get("foot_lock_halflife", c.foot_lock_halflife);
  get("contact_height", c.contact_height);
  get("contact_speed", c.contact_speed);
}

std::vector<NativeTensor> encode_pose_database(const PoseDatabase& db) {
  const int64_t M = db.channels.size(), K = db.rank(), N = db.frames();
  std::vector<float> channels(db.channels.begin(), db.channels.end());
  return {{"channels", {M}, channels},
          {"mean", {2 * M}, db.mean},
          {"basis", {K, 2 * M}, db.basis},
          {"keys", {N, K}, db.keys},
          {"poses", {N, M}, db.poses},
          {"next", {N, M}, db.next}};
}

PoseDatabase decode_pose_database(const std::vector<NativeTensor>& tensors, int feature_dim,
                                  const std::string& where) {
  auto find = [&](const std::string& name, size_t rank) -> const NativeTensor& {
    for (const NativeTensor& t : tensors)
      if (t.name == name) {
        if (t.shape.size() != rank)
          throw ParseError(fmt::format("{}: tensor '{}' has {} dimensions, expected {}", where, name,
                                       t.shape.size(), rank));
        return t;
      }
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
  return db;
}

MotionFilters::MotionFilters(FilterConfig config, PoseDatabase db, double fps)
    : config_(config), db_(std::move(db)) {
  config_.validate();
  if (config_.projection > 0 && db_.frames() == 0)
    throw InvalidArgument("filters: projection is on but the model has no pose database (" +
                          std::string(kPoseDatabaseFile) + ")");
  if (config_.heading_seconds > 0) turn_rate_ = 1.0 / std::max(1.0, config_.heading_seconds * fps);
  search_ = PoseSearch(db_.basis, db_.keys, db_.rank());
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
  return search_.nearest(key.data());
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

void MotionFilters::apply(const float* before, const float* cur, float* next, double& turn_mean,
                          const Normalizer& normalizer) const {
  const size_t D = normalizer.mean.size();
  if (config_.smoothing > 0) {
    const float keep = static_cast<float>(config_.smoothing);
    for (size_t d = 0; d < D; ++d)
      next[d] = cur[d] + (1 - keep) * (next[d] - cur[d]) + keep * (cur[d] - before[d]);
  }
  if (config_.projection > 0) {
    const float* target = db_.next.data() + nearest(cur, before) * db_.channels.size();
    const float pull = static_cast<float>(config_.projection);
    for (size_t m = 0; m < db_.channels.size(); ++m) {
      float& v = next[db_.channels[m]];
      v += pull * (target[m] - v);
    }
  }
  if (config_.heading_seconds > 0) {
    const size_t h = FeatureLayout::kHeadingChange;
    const double turn = normalizer.denormalized(h, next[h]);
    turn_mean += turn_rate_ * (turn - turn_mean);
    if (!normalizer.constant[h])
      next[h] = static_cast<float>((turn - turn_mean - normalizer.mean[h]) / normalizer.std[h]);
  }
}

}  // namespace motion
