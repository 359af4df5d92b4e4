#include "server/transport/requests.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace motion::server {
namespace {

void check_pose(const google::protobuf::RepeatedField<double>& values, const ModelInfo& info,
                const std::string& field) {
  check_pose_values(values.data(), static_cast<size_t>(values.size()), info.channel_names, field);
}

AxisDir to_axis(v1::Axis axis, const std::string& field) {
  switch (axis) {
    case v1::AXIS_POSITIVE_X: return AxisDir::kPosX;
    case v1::AXIS_NEGATIVE_X: return AxisDir::kNegX;
    case v1::AXIS_POSITIVE_Y: return AxisDir::kPosY;
    case v1::AXIS_NEGATIVE_Y: return AxisDir::kNegY;
    case v1::AXIS_POSITIVE_Z: return AxisDir::kPosZ;
    case v1::AXIS_NEGATIVE_Z: return AxisDir::kNegZ;
    default: throw InvalidArgument(field + ": unknown axis " + std::to_string(axis));
  }
}

RootMode to_root_mode(v1::RootMotionMode mode, const std::string& field) {
  switch (mode) {
    case v1::ROOT_MOTION_MODE_UNSPECIFIED:
    case v1::ROOT_MOTION_MODE_WORLD: return RootMode::kWorld;
    case v1::ROOT_MOTION_MODE_IN_PLACE: return RootMode::kInPlace;
    default: throw InvalidArgument(field + ": unknown root motion mode " + std::to_string(mode));
  }
}

double to_unit_metres(v1::LengthUnit unit, const std::string& field) {
  switch (unit) {
    case v1::LENGTH_UNIT_UNSPECIFIED: return 0;
    case v1::LENGTH_UNIT_CENTIMETRES: return 0.01;
    case v1::LENGTH_UNIT_METRES: return 1;
    default: throw InvalidArgument(field + ": unknown length unit " + std::to_string(unit));
  }
}

}  // namespace

OutputSpace to_output_space(const v1::OutputSpace& req, OutputFormat format, const std::string& field) {
  OutputSpace out;
  out.root = to_root_mode(req.root_motion(), field + ".root_motion");
  if (req.up_axis() != v1::AXIS_UNSPECIFIED) {
    out.up = to_axis(req.up_axis(), field + ".up_axis");
    if (out.up != AxisDir::kPosY && out.up != AxisDir::kPosZ)
      throw InvalidArgument(field + ".up_axis: " + v1::Axis_Name(req.up_axis()) +
                            " is not an up axis (AXIS_POSITIVE_Y or AXIS_POSITIVE_Z)");
  }
  // Blender's convention for z up: the character faces -y.
  out.facing = out.up == AxisDir::kPosZ ? AxisDir::kNegY : AxisDir::kPosZ;
  if (req.facing_axis() != v1::AXIS_UNSPECIFIED) {
    out.facing = to_axis(req.facing_axis(), field + ".facing_axis");
    const Vec3 u = axis_vector(out.up), f = axis_vector(out.facing);
    if (u[0] * f[0] + u[1] * f[1] + u[2] * f[2] != 0)
      throw InvalidArgument(field + ".facing_axis: " + v1::Axis_Name(req.facing_axis()) +
                            " is not perpendicular to the up axis " +
                            (out.up == AxisDir::kPosZ ? "AXIS_POSITIVE_Z" : "AXIS_POSITIVE_Y"));
  }
  out.unit_metres = to_unit_metres(req.unit(), field + ".unit");
  if (format == OutputFormat::kFeatures && !out.is_default())
    throw InvalidArgument(field + ": the features format has no axes, unit or root motion; leave " +
                          field + " unset");
  if (req.has_target_rig()) {
    if (format == OutputFormat::kFeatures)
      throw InvalidArgument(field + ".target_rig: the features format has no skeleton to retarget");
    out.rig.bvh_hierarchy = req.target_rig().bvh_hierarchy();
    out.rig.preset = req.target_rig().preset();
    out.rig.joint_map.insert(req.target_rig().joint_map().begin(), req.target_rig().joint_map().end());
    if (out.rig.empty()) throw InvalidArgument(field + ".target_rig: needs bvh_hierarchy or preset");
  }
  return out;
}

OutputFormat generator_format(OutputFormat format, const OutputSpace& output) {
  return output.is_default() ? format : OutputFormat::kChannels;
}

OpenParams check_open(const v1::OpenSession& req, const ServerConfig& cfg) {
  if (!std::isfinite(req.fps()) || req.fps() < 0)
    throw InvalidArgument("open.fps: " + std::to_string(req.fps()) + " is not a number >= 0");
  if (req.fps() > cfg.max_fps)
    throw InvalidArgument("open.fps: " + std::to_string(req.fps()) + " is above the server's max_fps " +
                          std::to_string(cfg.max_fps));
  if (req.max_frames() < 0)
    throw InvalidArgument("open.max_frames: " + std::to_string(req.max_frames()) + " is negative");
  if (cfg.max_frames_per_session > 0 && req.max_frames() > cfg.max_frames_per_session)
    throw InvalidArgument("open.max_frames: " + std::to_string(req.max_frames()) +
                          " is above the server's max_frames_per_session " +
                          std::to_string(cfg.max_frames_per_session));
  OpenParams p;
  p.fps = req.fps();
  p.max_frames = req.max_frames() > 0 ? req.max_frames() : cfg.max_frames_per_session;
  p.noise_scale = to_noise_scale(req.has_noise_scale(), req.noise_scale(), "open.noise_scale");
  p.format = to_format(req.format(), "open.format");
  p.output = to_output_space(req.output(), p.format, "open.output");
  return p;
}

GenerateParams check_generate(const v1::GenerateRequest& req, const ServerConfig& cfg) {
  if (req.count() < 1) throw InvalidArgument("count: " + std::to_string(req.count()) + " is not >= 1");
  if (req.frames() < 1)
    throw InvalidArgument("frames: " + std::to_string(req.frames()) + " is not >= 1");
  const int64_t total = static_cast<int64_t>(req.count()) * req.frames();
  if (total > cfg.max_generate_frames)
    throw ResourceExhausted("count * frames = " + std::to_string(total) +
                            " is above the server's max_generate_frames " +
                            std::to_string(cfg.max_generate_frames));
  GenerateParams p;
  p.count = req.count();
  p.frames = req.frames();
  p.noise_scale = to_noise_scale(req.has_noise_scale(), req.noise_scale(), "noise_scale");
  p.format = to_format(req.format(), "format");
  p.bvh = req.bvh();
  if (p.bvh && p.format != OutputFormat::kChannels)
    throw InvalidArgument("bvh: BVH text needs format OUTPUT_FORMAT_CHANNELS");
  p.output = to_output_space(req.output(), p.format, "output");
  p.glb = req.glb();
  if (p.glb && p.format != OutputFormat::kChannels)
    throw InvalidArgument("glb: glTF output needs format OUTPUT_FORMAT_CHANNELS");
  if (p.glb && p.output.up != AxisDir::kPosY)
    throw InvalidArgument("glb: glTF is y up; leave output.up_axis unset or AXIS_POSITIVE_Y");
  return p;
}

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
      check_pose(p.values(), info, field + ".pose.values");
      if (p.previous_values_size() > 0) check_pose(p.previous_values(), info, field + ".pose.previous_values");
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

PointSpace point_space(const OutputSpace& output, OutputFormat format, const OutputTransform* transform) {
  return {output, format, transform && transform->retarget() ? transform->retarget()->leg_scale() : 1.0};
}

ControlRequest to_control(const v1::Control& c, const ModelInfo& info, const PointSpace& points,
                          const std::string& field) {
  ControlRequest r;
  if (c.has_heading_deg()) r.heading = c.heading_deg() * M_PI / 180;
  if (c.has_speed_mps()) r.speed = c.speed_mps();
  r.gait = c.gait();
  r.motion_style = c.motion_style();
  if (c.path_size() > static_cast<int>(kMaxWaypoints))  // before any is converted
    throw InvalidArgument(field + ".path: " + std::to_string(c.path_size()) + " waypoints, at most " +
                          std::to_string(kMaxWaypoints));
  for (const v1::Waypoint& w : c.path()) {
    const auto [x, z] = model_ground_metres(points.output, points.format, info.unit_metres, {w.x(), w.y(), w.z()});
    r.path.push_back({x / points.leg_scale, z / points.leg_scale, w.has_speed_mps() ? w.speed_mps() : 0.0});
    if (w.has_speed_mps() && !(w.speed_mps() > 0))  // 0 would read as "keep"
      throw InvalidArgument(field + ".path[" + std::to_string(r.path.size() - 1) + "].speed_mps: " +
                            std::to_string(w.speed_mps()) + " is not a speed > 0");
  }
  if (r.empty()) return r;
  if (!info.control)
    throw InvalidArgument(field + ": model " + info.version + " takes no control (ModelDetail.control is unset)");
  check_control(*info.control, r, field);
  return r;
}

std::vector<std::pair<int64_t, ControlRequest>> to_timed_controls(
    const google::protobuf::RepeatedPtrField<v1::TimedControl>& controls, int64_t frames, const ModelInfo& info,
    const PointSpace& points, const std::string& path) {
  std::vector<std::pair<int64_t, ControlRequest>> out;
  for (int i = 0; i < controls.size(); ++i) {
    const v1::TimedControl& t = controls.Get(i);
    const std::string field = path + "[" + std::to_string(i) + "]";
    if (t.frame() < 0 || (frames > 0 && t.frame() >= frames))
      throw InvalidArgument(field + ".frame: " + std::to_string(t.frame()) + " is outside [0, " +
                            (frames > 0 ? "frames " + std::to_string(frames) + ")" : "inf)"));
    if (!out.empty() && t.frame() < out.back().first)
      throw InvalidArgument(field + ".frame: " + std::to_string(t.frame()) + " comes before the frame before it (" +
                            std::to_string(out.back().first) + ")");
    out.emplace_back(t.frame(), to_control(t.control(), info, points, field + ".control"));
  }
  return out;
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
  if (!std::isfinite(value) || value < 0 || value > kMaxNoiseScale)
    throw InvalidArgument(field + ": " + std::to_string(value) + " is not in [0, " +
                          std::to_string(static_cast<int>(kMaxNoiseScale)) + "]");
  return value;
}

std::shared_ptr<LoadedModel> resolve_model(ModelRegistry& registry, const std::string& version,
                                           const std::string& field) {
  return with_field(field, [&] { return registry.get(version); });
}

uint64_t random_rng_seed() {
  static thread_local std::mt19937_64 rng(std::random_device{}());
  uint64_t s = 0;
  while (s == 0) s = rng();
  return s;
}

}  // namespace motion::server
