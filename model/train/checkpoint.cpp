#include "model/train/checkpoint.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <limits>
#include <map>
#include <set>
#include <system_error>

#include <fmt/format.h>

#include "model/data/bvh.h"
#include "model/data/data_licence.h"
#include "model/data/error.h"
#include "model/generate/foot_lock.h"
#include "model/runtime/native_weights.h"

namespace motion {

namespace fs = std::filesystem;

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

// Floats as JSON numbers that print as the float's shortest decimal ("0.03171", where the float
// widened to double prints "0.03170999884605408"; nlohmann's printer is shortest for nearly every
// double) and read back as the same float.
static nlohmann::json float_array(const std::vector<float>& values) {
  nlohmann::json out = nlohmann::json::array();
  char text[32];
  for (float v : values) {
    const char* end = std::to_chars(text, text + sizeof text, v).ptr;
    double shortest = v;
    std::from_chars(text, end, shortest);
    out.push_back(shortest);
  }
  return out;
}

nlohmann::json make_manifest(const TrainConfig& config, const Dataset& dataset) {
  const FeatureLayout& layout = dataset.layout;
  nlohmann::json seeds = nlohmann::json::array();
  // One resampling phase per trial; with config.seed_clips, that many trials of each label,
  // evenly spaced over its test trials in split order.
  std::map<std::string, std::vector<const FeatureClip*>> by_label;
  std::set<std::string> seen;
  for (const FeatureClip& clip : dataset.test)
    if (seen.insert(clip.trial).second) by_label[label_of(clip)].push_back(&clip);
  std::set<const FeatureClip*> kept;
  for (const auto& [label, clips] : by_label) {
    const size_t n = config.seed_clips > 0 ? std::min<size_t>(config.seed_clips, clips.size()) : clips.size();
    for (size_t k = 0; k < n; ++k) kept.insert(clips[k * clips.size() / n]);
  }
  for (const FeatureClip& clip : dataset.test) {
    if (!kept.count(&clip)) continue;
    std::vector<float> rounded(clip.values);
    for (float& v : rounded) v = std::round(v * 1e5f) / 1e5f;
    seeds.push_back({{"trial", clip.trial}, {"label", label_of(clip)}, {"frames", clip.frames},
                     {"features", float_array(rounded)}});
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
  nlohmann::json manifest = {
      {"limits", {{"min", float_array(lo)}, {"max", float_array(hi)}}},
      {"format", kManifestFormat},
      {"variant", choice_name(config.model.variant)},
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
       {{"mean", float_array(dataset.normalizer.mean)}, {"std", float_array(dataset.normalizer.std)},
        {"constant", constant}}},
      {"split",
       {{"seed", config.data.split_seed},
        {"test_fraction", config.data.test_fraction},
        {"validation_fraction", config.data.validation_fraction},
        {"train_trials", dataset.train_trials},
        {"validation_trials", dataset.validation_trials},
        {"test_trials", dataset.test_trials}}},
      {"seeds", seeds},
      {"default_style", choice_name(config.style_mode)},
      // The split this run's validation losses were measured on, so its choices were made on;
      // whoever ships a model chosen otherwise records that instead (models/README.md).
      {"chosen_on", dataset.validation.empty() ? "test" : "validation"},
      {"git_commit", git_commit()},
  };
  // One release today; a model pooling several would list each.
  record_data_sources(manifest, {data_source(config.data.release)});
  return manifest;
}

nlohmann::json foot_ground_entry(const Dataset& dataset) {
  std::vector<Motion> trials;
  for (const std::string& trial : dataset.train_trials)
    for (const IndexRow& row : dataset.rows)
      if (row.trial == trial) trials.push_back(resample(read_trial(dataset.config.data_root, row), dataset.config.fps, 0));
  const auto ground = estimate_foot_ground(dataset.layout.skeleton, trials, dataset.layout.up_axis);
  return ground ? nlohmann::json(*ground) : nlohmann::json();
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

std::string native_weights_bytes(const torch::nn::Module& vae) {
  std::vector<NativeTensor> tensors;
  for (const auto& p : vae.named_parameters()) {
    // Training only (model_config.h: Posterior).
    if (p.key().rfind("posterior.", 0) == 0) continue;
    const torch::Tensor value = p.value().detach().to(torch::kFloat).contiguous();
    NativeTensor t;
    t.name = p.key();
    t.shape.assign(value.sizes().begin(), value.sizes().end());
    t.values.assign(value.data_ptr<float>(), value.data_ptr<float>() + value.numel());
    tensors.push_back(std::move(t));
  }
  return encode_native_weights(tensors);
}

void record_native_weights(nlohmann::json& manifest, const std::string& bytes) {
  manifest["native_weights"] = {{"file", kNativeWeightsFile}, {"crc32", crc32_hex(crc32_of(bytes))},
                                {"bytes", bytes.size()}};
}

}  // namespace motion
