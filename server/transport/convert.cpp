#include "server/transport/convert.h"

namespace motion::server {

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
  fill_data_sources(info.data_sources, out);
}

void fill_data_source(const DataSource& source, v1::DataSource* out) {
  out->set_release(source.release);
  out->set_dataset(source.dataset);
  out->set_licence(source.licence);
  out->set_commercial_use(source.commercial_use);
  out->set_attribution(source.attribution);
  out->set_description(source.description);
}

}  // namespace motion::server
