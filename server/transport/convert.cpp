#include "server/transport/convert.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "model/data/error.h"

namespace motion::server {
namespace {

void check_pose(const google::protobuf::RepeatedField<double>& values, size_t expected,
                const std::string& field) {
  if (static_cast<size_t>(values.size()) != expected)
    throw InvalidArgument(field + ": expected " + std::to_string(expected) +
                          " values (one per channel), got " + std::to_string(values.size()));
  for (int i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      throw InvalidArgument(field + "[" + std::to_string(i) + "]: not a finite number");
}

}  // namespace

Seed to_seed(const v1::Seed& seed, const ModelInfo& info, const std::string& field) {
  Seed out;
  switch (seed.kind_case()) {
    case v1::Seed::KIND_NOT_SET:
    case v1::Seed::kRandom:
      out.kind = Seed::Kind::kRandom;
      break;
    case v1::Seed::kDataset: {
      const auto& d = seed.dataset();
      const auto it = std::find(info.seed_trials.begin(), info.seed_trials.end(), d.trial());
      if (it == info.seed_trials.end())
        throw NotFound(field + ".dataset.trial: '" + d.trial() +
                       "' is not a seed trial of model " + info.version);
      const size_t t = static_cast<size_t>(it - info.seed_trials.begin());
      const int frames = t < info.seed_trial_frames.size() ? info.seed_trial_frames[t] : 0;
      if (d.frame() < 0 || (frames > 0 && d.frame() >= frames))
        throw InvalidArgument(field + ".dataset.frame: " + std::to_string(d.frame()) +
                              " is outside trial " + d.trial() + " (0.." +
                              std::to_string(frames - 1) + ")");
      out.kind = Seed::Kind::kDataset;
      out.trial = d.trial();
      out.frame = d.frame();
      break;
    }
    case v1::Seed::kPose: {
      const auto& p = seed.pose();
      const size_t channels = info.channel_names.size();
      check_pose(p.values(), channels, field + ".pose.values");
      if (p.previous_values_size() > 0)
        check_pose(p.previous_values(), channels, field + ".pose.previous_values");
      out.kind = Seed::Kind::kPose;
      out.pose.assign(p.values().begin(), p.values().end());
      out.previous_pose.assign(p.previous_values().begin(), p.previous_values().end());
      break;
    }
    default:
      throw InvalidArgument(field + ": unknown seed kind");
  }
  return out;
}

StyleMode to_style(v1::StyleMode style, const ModelInfo& info, const std::string& field) {
  switch (style) {
    case v1::STYLE_MODE_UNSPECIFIED: return info.default_style;
    case v1::STYLE_MODE_ONES: return StyleMode::kOnes;
    case v1::STYLE_MODE_CURRENT: return StyleMode::kCurrent;
    default:
      throw InvalidArgument(field + ": unknown style mode " + std::to_string(style));
  }
}

OutputFormat to_format(v1::OutputFormat format, const std::string& field) {
  switch (format) {
    case v1::OUTPUT_FORMAT_UNSPECIFIED:
    case v1::OUTPUT_FORMAT_CHANNELS: return OutputFormat::kChannels;
    case v1::OUTPUT_FORMAT_POSITIONS: return OutputFormat::kPositions;
    case v1::OUTPUT_FORMAT_FEATURES: return OutputFormat::kFeatures;
    default:
      throw InvalidArgument(field + ": unknown output format " + std::to_string(format));
  }
}

float to_noise_scale(bool has_value, float value, const std::string& field) {
  if (!has_value) return 1.0f;
  if (!std::isfinite(value) || value < 0 || value > 10)
    throw InvalidArgument(field + ": " + std::to_string(value) + " is not in [0, 10]");
  return value;
}

v1::StyleMode to_proto(StyleMode style) {
  return style == StyleMode::kOnes ? v1::STYLE_MODE_ONES : v1::STYLE_MODE_CURRENT;
}

v1::OutputFormat to_proto(OutputFormat format) {
  switch (format) {
    case OutputFormat::kPositions: return v1::OUTPUT_FORMAT_POSITIONS;
    case OutputFormat::kFeatures: return v1::OUTPUT_FORMAT_FEATURES;
    default: return v1::OUTPUT_FORMAT_CHANNELS;
  }
}

void fill_skeleton(const ModelInfo& info, v1::Skeleton* out) {
  out->set_bvh_hierarchy(info.bvh_hierarchy);
  for (const auto& n : info.joint_names) out->add_joint_names(n);
  for (int p : info.joint_parents) out->add_joint_parents(p);
  for (const auto& n : info.channel_names) out->add_channel_names(n);
  out->set_unit_metres(info.unit_metres);
}

std::vector<std::string> value_names(const ModelInfo& info, OutputFormat format) {
  switch (format) {
    case OutputFormat::kPositions: {
      std::vector<std::string> names;
      for (const auto& j : info.joint_names)
        for (const char* axis : {".x", ".y", ".z"}) names.push_back(j + axis);
      return names;
    }
    case OutputFormat::kFeatures: return info.feature_names;
    default: return info.channel_names;
  }
}

void fill_model_detail(const ModelInfo& info, v1::ModelDetail* out) {
  fill_skeleton(info, out->mutable_skeleton());
  for (const auto& n : info.feature_names) out->add_feature_names(n);
  out->set_default_style(to_proto(info.default_style));
  for (size_t i = 0; i < info.seed_trials.size(); ++i) {
    auto* t = out->add_seed_trials();
    t->set_trial(info.seed_trials[i]);
    t->set_frames(i < info.seed_trial_frames.size() ? info.seed_trial_frames[i] : 0);
  }
}

uint64_t random_rng_seed() {
  static thread_local std::mt19937_64 rng(std::random_device{}());
  uint64_t s = 0;
  while (s == 0) s = rng();
  return s;
}

}  // namespace motion::server
