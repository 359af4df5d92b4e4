#include "server/transport/convert.h"

#include <cmath>

#include "model/data/bvh.h"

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

void fill_skeleton(const ModelInfo& info, const OutputTransform* output, v1::Skeleton* out) {
  if (!output) return fill_skeleton(info, out);
  const Skeleton& sk = output->skeleton();
  out->set_bvh_hierarchy(bvh_hierarchy(sk));
  for (const Joint& j : sk.joints) {
    out->add_joint_names(j.name);
    out->add_joint_parents(j.parent);
  }
  for (const auto& n : sk.channel_names()) out->add_channel_names(n);
  out->set_unit_metres(output->unit_metres());
}

void fill_retargeting(const Retarget& r, v1::Retargeting* out) {
  for (const JointMatch& m : r.matches()) {
    auto* match = out->add_matches();
    match->set_rig_joint(m.rig_joint);
    match->set_model_joint(m.model_joint);
  }
  out->set_leg_scale(r.leg_scale());
}

namespace {

v1::Axis to_proto(AxisDir axis) {
  switch (axis) {
    case AxisDir::kPosX: return v1::AXIS_POSITIVE_X;
    case AxisDir::kNegX: return v1::AXIS_NEGATIVE_X;
    case AxisDir::kPosY: return v1::AXIS_POSITIVE_Y;
    case AxisDir::kNegY: return v1::AXIS_NEGATIVE_Y;
    case AxisDir::kPosZ: return v1::AXIS_POSITIVE_Z;
    default: return v1::AXIS_NEGATIVE_Z;
  }
}

}  // namespace

void fill_output_space(const OutputSpace& space, OutputFormat format, double unit_metres,
                       v1::OutputSpace* out) {
  out->set_root_motion(space.root == RootMode::kInPlace ? v1::ROOT_MOTION_MODE_IN_PLACE
                                                        : v1::ROOT_MOTION_MODE_WORLD);
  out->set_up_axis(to_proto(space.up));
  out->set_facing_axis(to_proto(space.facing));
  // Positions are in metres unless asked otherwise, whatever the skeleton's file unit.
  const double unit = format == OutputFormat::kPositions && space.unit_metres == 0 ? 1 : unit_metres;
  if (format != OutputFormat::kFeatures && unit == 0.01) out->set_unit(v1::LENGTH_UNIT_CENTIMETRES);
  if (format != OutputFormat::kFeatures && unit == 1) out->set_unit(v1::LENGTH_UNIT_METRES);
}

void fill_root_motion(const RootMotion& m, v1::RootMotion* out) {
  out->set_velocity_x(m.velocity[0]);
  out->set_velocity_y(m.velocity[1]);
  out->set_velocity_z(m.velocity[2]);
  out->set_turn_rate(m.turn_rate);
  out->set_dt(m.dt);
}

RootMotion from_proto(const v1::RootMotion& m) {
  RootMotion out;
  out.velocity = {m.velocity_x(), m.velocity_y(), m.velocity_z()};
  out.turn_rate = m.turn_rate();
  out.dt = m.dt();
  return out;
}

std::unique_ptr<OutputTransform> make_output_transform(const LoadedModel& model, OutputFormat format,
                                                       const OutputSpace& space) {
  if (space.is_default()) return nullptr;
  return std::make_unique<OutputTransform>(model.skeleton, format, space, model.info().fps);
}

std::vector<std::string> value_names(const ModelInfo& info, const OutputTransform* output, OutputFormat format) {
  std::vector<std::string> joints = info.joint_names;
  if (output) {
    joints.clear();
    for (const Joint& j : output->skeleton().joints) joints.push_back(j.name);
  }
  switch (format) {
    case OutputFormat::kPositions: {
      std::vector<std::string> names;
      for (const auto& j : joints)
        for (const char* axis : {".x", ".y", ".z"}) names.push_back(j + axis);
      return names;
    }
    case OutputFormat::kFeatures: return info.feature_names;
    default: return output ? output->skeleton().channel_names() : info.channel_names;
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
  if (info.control) fill_control_range(*info.control, out->mutable_control());
}

void fill_control_range(const ControlRange& range, v1::ControlRange* out) {
  for (const auto& [name, speed] : range.gait_speed) {
    auto* g = out->add_gaits();
    g->set_name(name);
    g->set_speed_mps(speed);
  }
  out->set_speed_min_mps(range.speed_min);
  out->set_speed_max_mps(range.speed_max);
  out->set_max_turn_rate_deg_s(range.max_turn_rate * 180 / M_PI);
  for (const std::string& s : range.motion_styles) out->add_motion_styles(s);
}

void fill_control(const ControlTarget& target, const ControlRange& range, v1::Control* out) {
  const double deg = std::fmod(target.heading * 180 / M_PI, 360.0);
  out->set_heading_deg(deg < 0 ? deg + 360 : deg);
  out->set_speed_mps(target.speed);
  if (!range.motion_styles.empty()) out->set_motion_style(range.motion_styles.at(target.style));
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
