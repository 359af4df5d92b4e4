#include "model/train/checkpoint.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <limits>
#include <set>
#include <system_error>

#include <fmt/format.h>

#include "model/data/bvh.h"
#include "model/data/error.h"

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

// The commit of the checkout this program was built in: git runs in the executable's directory
// (a build directory inside the checkout), not the caller's working directory, and "-dirty"
// marks uncommitted changes.
static std::string git_commit() {
  std::error_code ec;
  const std::string dir = fs::read_symlink("/proc/self/exe", ec).parent_path().string();
  if (ec || dir.find('\'') != std::string::npos) return "unknown";
  const std::string command = "git -C '" + dir + "' describe --always --dirty --abbrev=40 --exclude='*' 2>/dev/null";
  std::string out;
  if (FILE* pipe = popen(command.c_str(), "r")) {
    char buffer[128];
    while (fgets(buffer, sizeof buffer, pipe)) out += buffer;
    pclose(pipe);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out.empty() ? "unknown" : out;
}

static std::string label_of(const FeatureClip& clip) { return clip.label; }

nlohmann::json make_manifest(const TrainConfig& config, const Dataset& dataset) {
  const FeatureLayout& layout = dataset.layout;
  nlohmann::json seeds = nlohmann::json::array();
  std::set<std::string> seen;
  for (const FeatureClip& clip : dataset.test) {
    if (!seen.insert(clip.trial).second) continue;  // one resampling phase per trial
    std::vector<float> rounded(clip.values);
    for (float& v : rounded) v = std::round(v * 1e5f) / 1e5f;
    seeds.push_back({{"trial", clip.trial}, {"label", label_of(clip)}, {"frames", clip.frames},
                     {"features", rounded}});
  }
  std::vector<int> constant(dataset.normalizer.constant.begin(), dataset.normalizer.constant.end());
  const size_t D = layout.names.size();
  std::vector<float> lo(D, std::numeric_limits<float>::max()), hi(D, -std::numeric_limits<float>::max());
  for (const FeatureClip& clip : dataset.train) {
    std::vector<float> v(clip.values);
    dataset.normalizer.normalize(v);
    for (size_t i = 0; i < v.size(); ++i) {
      lo[i % D] = std::min(lo[i % D], v[i]);
      hi[i % D] = std::max(hi[i % D], v[i]);
    }
  }
  return {
      {"limits", {{"min", lo}, {"max", hi}}},
      {"format", kManifestFormat},
      {"variant", config.model.variant},
      {"config", config},
      {"skeleton", skeleton_to_json(layout.skeleton)},
      {"bvh_hierarchy", bvh_hierarchy(layout.skeleton)},
      {"channels", layout.skeleton.channel_names()},
      {"features",
       {{"names", layout.names},
        {"joint_of", layout.joint_of},
        {"up_axis", layout.up_axis},
        {"definition",
         "root height, root orientation with heading removed, heading change since the previous "
         "frame, planar displacement in the heading frame, then every non-root joint's rotation "
         "channels in file order; radians, unwrapped; normalised per channel"}}},
      {"fps", config.data.fps},
      {"normalizer",
       {{"mean", dataset.normalizer.mean}, {"std", dataset.normalizer.std}, {"constant", constant}}},
      {"split",
       {{"seed", config.data.split_seed},
        {"test_fraction", config.data.test_fraction},
        {"validation_fraction", config.data.validation_fraction},
        {"train_trials", dataset.train_trials},
        {"validation_trials", dataset.validation_trials},
        {"test_trials", dataset.test_trials}}},
      {"seeds", seeds},
      {"default_style", config.style_mode},
      // The split this run's validation losses were measured on, so its choices were made on;
      // whoever ships a model chosen otherwise records that instead (models/README.md).
      {"chosen_on", dataset.validation.empty() ? "test" : "validation"},
      {"git_commit", git_commit()},
  };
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
  if (field<std::string>(m, "variant", path) != spec.train.model.variant)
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
  const auto style = field<std::string>(m, "default_style", path);
  if (style != "ones" && style != "current")
    throw ParseError(path + ": default_style '" + style + "' is not ones or current");
  return spec;
}

void write_checkpoint(const std::string& dir, const nlohmann::json& manifest,
                      const std::function<void(const std::string& tmp_dir)>& write_files) {
  const fs::path target = fs::absolute(dir);
  fs::create_directories(target.parent_path());
  std::random_device rd;
  const fs::path tmp = target.parent_path() /
                       fmt::format(".{}.tmp-{:x}", target.filename().string(), rd());
  fs::create_directories(tmp);
  try {
    write_files(tmp.string());
    std::ofstream out(tmp / "manifest.json");
    out << manifest.dump(1) << "\n";
    out.close();
    if (!out) throw std::runtime_error("cannot write " + (tmp / "manifest.json").string());
    if (fs::exists(target)) {
      // Swap: move the old version aside, move the new one in, then delete the old one.
      const fs::path old = target.parent_path() / fmt::format(".{}.old-{:x}", target.filename().string(), rd());
      fs::rename(target, old);
      fs::rename(tmp, target);
      fs::remove_all(old);
    } else {
      fs::rename(tmp, target);
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    throw;
  }
}

void add_module(torch::serialize::OutputArchive& archive, const torch::nn::Module& module,
                const std::string& prefix) {
  for (const auto& p : module.named_parameters()) archive.write(prefix + "." + p.key(), p.value());
  for (const auto& b : module.named_buffers()) archive.write(prefix + "." + b.key(), b.value(), true);
}

void load_module(const std::string& path, torch::nn::Module& module, const std::string& prefix) {
  if (!fs::exists(path)) throw NotFound(path + ": missing");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw ParseError(path + ": not a readable libtorch archive (truncated or corrupt): " +
                     std::string(e.what_without_backtrace()).substr(0, 200));
  }
  torch::NoGradGuard no_grad;
  auto copy = [&](const std::string& name, torch::Tensor& target, bool buffer) {
    torch::Tensor value;
    bool ok = false;
    try {
      ok = archive.try_read(prefix + "." + name, value, buffer);
    } catch (const c10::Error& e) {
      throw ParseError(path + ": cannot read " + prefix + "." + name + ": " +
                       std::string(e.what_without_backtrace()).substr(0, 200));
    }
    if (!ok) throw ParseError(path + ": missing tensor " + prefix + "." + name);
    if (value.sizes() != target.sizes())
      throw ParseError(fmt::format("{}: tensor {}.{} has shape {} but the manifest's model needs {} "
                                   "(weights of another skeleton or config?)",
                                   path, prefix, name, fmt::join(value.sizes(), "x"),
                                   fmt::join(target.sizes(), "x")));
    if (!torch::isfinite(value).all().item<bool>())
      throw ParseError(path + ": tensor " + prefix + "." + name + " has non-finite values");
    target.copy_(value);
  };
  for (auto& p : module.named_parameters()) copy(p.key(), p.value(), false);
  for (auto& b : module.named_buffers()) copy(b.key(), b.value(), true);
}

}  // namespace motion
