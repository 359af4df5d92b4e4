#include "model/generate/model_spec.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <fmt/format.h>

#include "model/data/error.h"
#include "model/runtime/native_weights.h"

namespace motion {

namespace fs = std::filesystem;

static const std::map<Channel, std::string> kChannelNames = {
    {Channel::kXposition, "Xposition"}, {Channel::kYposition, "Yposition"},
    {Channel::kZposition, "Zposition"}, {Channel::kXrotation, "Xrotation"},
    {Channel::kYrotation, "Yrotation"}, {Channel::kZrotation, "Zrotation"}};

nlohmann::json skeleton_to_json(const Skeleton& skeleton) {
  nlohmann::json joints = nlohmann::json::array();
  for (const Joint& joint : skeleton.joints) {
    nlohmann::json channels = nlohmann::json::array();
    for (Channel c : joint.channels) channels.push_back(kChannelNames.at(c));
    nlohmann::json j = {{"name", joint.name}, {"parent", joint.parent},
                        {"offset", joint.offset}, {"channels", channels}};
    if (joint.has_end_site) j["end_site"] = joint.end_site;
    joints.push_back(j);
  }
  return {{"unit_metres", skeleton.unit_metres}, {"joints", joints}};
}

Skeleton skeleton_from_json(const nlohmann::json& j) {
  Skeleton s;
  try {
    s.unit_metres = j.at("unit_metres").get<double>();
    for (const auto& jj : j.at("joints")) {
      Joint joint;
      joint.name = jj.at("name").get<std::string>();
      joint.parent = jj.at("parent").get<int>();
      joint.offset = jj.at("offset").get<std::array<double, 3>>();
      for (const auto& c : jj.at("channels")) {
        const auto name = c.get<std::string>();
        bool found = false;
        for (const auto& [channel, text] : kChannelNames)
          if (text == name) joint.channels.push_back(channel), found = true;
        if (!found) throw ParseError("skeleton: joint " + joint.name + ": unknown channel " + name);
      }
      if (jj.contains("end_site")) {
        joint.has_end_site = true;
        joint.end_site = jj.at("end_site").get<std::array<double, 3>>();
      }
      if (joint.parent >= static_cast<int>(s.joints.size()) || (joint.parent < 0 && !s.joints.empty()))
        throw ParseError("skeleton: joint " + joint.name + " has parent " +
                         std::to_string(joint.parent) + " (parents must precede children)");
      s.joints.push_back(joint);
    }
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(std::string("skeleton: ") + e.what());
  }
  if (s.joints.empty()) throw ParseError("skeleton: no joints");
  return s;
}

template <class T>
static T field(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.contains(key)) throw ParseError(where + ": missing field '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(where + ": field '" + key + "': " + e.what());
  }
}

void record_data_sources(nlohmann::json& manifest, const std::vector<DataSource>& sources) {
  nlohmann::json entries = nlohmann::json::array();
  for (const DataSource& s : sources)
    entries.push_back({{"release", s.release}, {"dataset", s.dataset}, {"licence", s.licence},
                       {"commercial_use", s.commercial_use}, {"attribution", s.attribution},
                       {"description", s.description}});
  manifest["data_sources"] = entries;
  manifest["commercial_use"] = commercial_use(sources);
}

std::vector<DataSource> manifest_data_sources(const nlohmann::json& m, const std::string& path) {
  const auto data = field<nlohmann::json>(field<nlohmann::json>(m, "config", path), "data", path + ": config");
  const auto release = field<std::string>(data, "release", path + ": config.data");
  auto source_of = [](const std::string& r, const std::string& where) -> const DataSource& {
    try {
      return data_source(r);
    } catch (const InvalidArgument& e) {
      throw ParseError(where + ": " + e.what());
    }
  };
  std::vector<DataSource> sources;
  if (!m.contains("data_sources")) {
    sources.push_back(source_of(release, path + ": config.data"));  // written before it recorded them
  } else {
    const auto entries = field<nlohmann::json>(m, "data_sources", path);
    if (!entries.is_array() || entries.empty()) throw ParseError(path + ": data_sources: not a non-empty list");
    for (size_t i = 0; i < entries.size(); ++i) {
      const std::string where = fmt::format("{}: data_sources[{}]", path, i);
      const DataSource& s = source_of(field<std::string>(entries[i], "release", where), where);
      // The terms a model was shipped under never change silently; the texts follow the table.
      const auto licence = field<std::string>(entries[i], "licence", where);
      const bool commercial = field<bool>(entries[i], "commercial_use", where);
      if (licence != s.licence || commercial != s.commercial_use)
        throw ParseError(fmt::format("{} ({}): licence '{}', commercial_use {} are not the table's '{}', {}",
                                     where, s.release, licence, commercial, s.licence, s.commercial_use));
      sources.push_back(s);
    }
    if (std::none_of(sources.begin(), sources.end(), [&](const DataSource& s) { return s.release == release; }))
      throw ParseError(path + ": data_sources do not list config.data.release '" + release + "'");
  }
  if (m.contains("commercial_use") && field<bool>(m, "commercial_use", path) != commercial_use(sources))
    throw ParseError(fmt::format("{}: commercial_use {} disagrees with its data_sources", path,
                                 field<bool>(m, "commercial_use", path)));
  return sources;
}

ModelSpec read_model_spec(const std::string& dir) {
  if (!fs::is_directory(dir)) throw NotFound("model directory " + dir + " does not exist");
  const std::string path = (fs::path(dir) / "manifest.json").string();
  std::ifstream in(path);
  if (!in) throw NotFound(path + ": missing (not a checkpoint directory)");
  ModelSpec spec;
  spec.dir = dir;
  try {
    spec.manifest = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(path + ": not valid JSON: " + e.what());
  }
  const auto& m = spec.manifest;
  if (!m.is_object()) throw ParseError(path + ": not a JSON object");
  const int format = field<int>(m, "format", path);
  if (format != kManifestFormat)
    throw ParseError(fmt::format("{}: format {} is not the supported {}", path, format, kManifestFormat));
  try {
    spec.train = field<TrainConfig>(m, "config", path);
    spec.train.validate();
  } catch (const InvalidArgument& e) {
    throw ParseError(path + ": " + e.what());
  }
  spec.data_sources = manifest_data_sources(m, path);
  if (field<std::string>(m, "variant", path) != choice_name(spec.train.model.variant))
    throw ParseError(path + ": 'variant' disagrees with config.model.variant");
  Skeleton skeleton = skeleton_from_json(field<nlohmann::json>(m, "skeleton", path));
  if (field<std::vector<std::string>>(m, "channels", path) != skeleton.channel_names())
    throw ParseError(path + ": 'channels' do not match the skeleton's channels");
  spec.layout = FeatureLayout::for_skeleton(skeleton, parse_rotation_format(spec.train.data.rotation));
  const auto features = field<nlohmann::json>(m, "features", path);
  const auto names = field<std::vector<std::string>>(features, "names", path + ": features");
  if (names != spec.layout.names)
    throw ParseError(fmt::format("{}: features.names ({} features) do not match the feature layout "
                                 "of the manifest's skeleton ({} features)",
                                 path, names.size(), spec.layout.names.size()));
  if (field<std::vector<int>>(features, "joint_of", path + ": features") != spec.layout.joint_of)
    throw ParseError(path + ": features.joint_of does not match the skeleton");
  if (std::abs(field<double>(m, "fps", path) - spec.train.data.fps) > 1e-9)
    throw ParseError(path + ": 'fps' disagrees with config.data.fps");
  const auto norm = field<nlohmann::json>(m, "normalizer", path);
  spec.normalizer.mean = field<std::vector<float>>(norm, "mean", path + ": normalizer");
  spec.normalizer.std = field<std::vector<float>>(norm, "std", path + ": normalizer");
  for (int c : field<std::vector<int>>(norm, "constant", path + ": normalizer"))
    spec.normalizer.constant.push_back(c != 0);
  const size_t D = spec.layout.names.size();
  if (spec.normalizer.mean.size() != D || spec.normalizer.std.size() != D ||
      spec.normalizer.constant.size() != D)
    throw ParseError(fmt::format("{}: normalizer has {} means, {} stds, {} flags for {} features",
                                 path, spec.normalizer.mean.size(), spec.normalizer.std.size(),
                                 spec.normalizer.constant.size(), D));
  for (size_t d = 0; d < D; ++d)
    if (!std::isfinite(spec.normalizer.mean[d]) || !(spec.normalizer.std[d] > 0) ||
        !std::isfinite(spec.normalizer.std[d]))
      throw ParseError(fmt::format("{}: normalizer channel {} ({}) has mean {} std {}", path, d,
                                   spec.layout.names[d], spec.normalizer.mean[d],
                                   spec.normalizer.std[d]));
  for (const auto& s : field<nlohmann::json>(m, "seeds", path)) {
    SeedClip seed;
    seed.trial = field<std::string>(s, "trial", path + ": seeds");
    seed.label = field<std::string>(s, "label", path + ": seeds");
    seed.clip.trial = seed.trial;
    seed.clip.label = seed.label;
    seed.clip.dim = static_cast<int>(D);
    seed.clip.frames = field<int>(s, "frames", path + ": seeds");
    seed.clip.values = field<std::vector<float>>(s, "features", path + ": seeds");
    if (seed.clip.frames < 1 || seed.clip.values.size() != D * static_cast<size_t>(seed.clip.frames))
      throw ParseError(fmt::format("{}: seed {} has {} values for {} frames of {} features", path,
                                   seed.trial, seed.clip.values.size(), seed.clip.frames, D));
    spec.seeds.push_back(std::move(seed));
  }
  if (spec.seeds.empty()) throw ParseError(path + ": no seed poses");
  if (m.contains("limits")) {
    const auto limits = m.at("limits");
    spec.limit_min = field<std::vector<float>>(limits, "min", path + ": limits");
    spec.limit_max = field<std::vector<float>>(limits, "max", path + ": limits");
    if (spec.limit_min.size() != D || spec.limit_max.size() != D)
      throw ParseError(fmt::format("{}: limits have {} / {} values for {} features", path,
                                   spec.limit_min.size(), spec.limit_max.size(), D));
  }
  if (spec.train.filters.projection > 0) {
    // The projector's poses: a file beside the weights, named with its CRC-32 in the manifest.
    const auto entry = field<nlohmann::json>(m, "pose_database", path);
    const std::string file = (fs::path(dir) / field<std::string>(entry, "file", path + ": pose_database")).string();
    const std::string bytes = read_file_bytes(file);
    const std::string crc = crc32_hex(crc32_of(bytes));
    if (crc != field<std::string>(entry, "crc32", path + ": pose_database"))
      throw ParseError(file + ": CRC-32 " + crc + " differs from the manifest's (a changed or damaged file)");
    spec.pose_database = decode_pose_database(decode_native_weights(bytes, file), static_cast<int>(D), file);
  }
  if (m.contains("foot_ground")) {
    try {
      spec.foot_ground = m.at("foot_ground").get<FootGround>();
    } catch (const nlohmann::json::exception& e) {
      throw ParseError(path + ": foot_ground: " + e.what());
    }
  }
  if (spec.train.model.control) {
    if (!m.contains("control")) throw ParseError(path + ": model.control is on but the manifest has no control");
    try {
      spec.control = m.at("control").get<ControlStats>();
    } catch (const ParseError& e) {
      throw ParseError(path + ": " + e.what());
    }
    if (spec.control->styles != spec.train.model.motion_styles)
      throw ParseError(path + ": control.styles differ from config.model.motion_styles (the network's one-hot)");
  }
  const auto style = field<std::string>(m, "default_style", path);
  if (style != "ones" && style != "current")
    throw ParseError(path + ": default_style '" + style + "' is not ones or current");
  return spec;
}

}  // namespace motion
