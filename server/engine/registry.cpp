#include "server/engine/registry.h"

#include <dlfcn.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/generate/model_spec.h"
#include "model/runtime/native_generator.h"
#include "server/engine/errors.h"
#include "server/operations/metrics.h"

namespace fs = std::filesystem;

namespace motion::server {
namespace {

// libblas.so.3 is whichever BLAS the system's alternatives pick; only OpenBLAS has this call
// (another BLAS keeps its own default).
void set_blas_threads(int threads) {
  using SetThreads = void (*)(int);
  if (auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    set(threads);
}

// Other artifacts share the models root (the evaluator's feature network): a directory is a
// model version unless its manifest parses and is not a generator checkpoint (no "variant").
// Hidden directories are versions being installed (a job's checkpoint copied in, then renamed).
// The manifest of a version (discarded when it does not parse); nothing for other directories.
std::optional<nlohmann::json> version_manifest(const fs::path& dir) {
  std::error_code ec;
  if (dir.filename().string().rfind('.', 0) == 0) return std::nullopt;
  if (!fs::is_directory(dir, ec) || !fs::exists(dir / "manifest.json", ec)) return std::nullopt;
  std::ifstream in(dir / "manifest.json");
  auto manifest = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (manifest.is_object() && !manifest.contains("variant")) return std::nullopt;
  return manifest;
}

}  // namespace

LoadedModel::~LoadedModel() {
  if (metrics) metrics->model_unloaded(version);
  spdlog::info("model {} unloaded", version);
}

ModelRegistry::ModelRegistry(std::string root, int max_batch, int warmup_batch, Metrics* metrics)
    : root_(std::move(root)),
      max_batch_(max_batch),
      warmup_batch_(warmup_batch),
      metrics_(metrics) {
  set_blas_threads(1);
}

std::vector<VersionStatus> ModelRegistry::list() const {
  std::vector<VersionStatus> out;
  std::error_code ec;
  for (fs::directory_iterator it(root_, ec), end; !ec && it != end; it.increment(ec)) {
    const auto manifest = version_manifest(it->path());
    if (!manifest) continue;
    VersionStatus s;
    s.version = it->path().filename().string();
    try {
      s.data_sources = manifest_data_sources(*manifest, (it->path() / "manifest.json").string());
    } catch (const ParseError&) {
      // Listed without sources, so never as fit for commercial use; loading it names the error.
    }
    out.push_back(std::move(s));
  }
  std::sort(out.begin(), out.end(),
            [](const VersionStatus& a, const VersionStatus& b) { return a.version < b.version; });
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& s : out) {
    s.active = active_ && active_->version == s.version;
    auto it = loaded_.find(s.version);
    if (it != loaded_.end()) s.loaded = it->second.lock();
  }
  return out;
}

std::shared_ptr<LoadedModel> ModelRegistry::active() const {
  std::lock_guard<std::mutex> lock(mu_);
  return active_;
}

std::shared_ptr<LoadedModel> ModelRegistry::get(const std::string& version) {
  if (version.empty()) {
    auto a = active();
    if (!a) throw NotFound("no model is active yet");
    return a;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = loaded_.find(version);
    if (it != loaded_.end())
      if (auto m = it->second.lock()) return m;
  }
  return load(version);
}

std::shared_ptr<LoadedModel> ModelRegistry::load(const std::string& version) {
  if (version == "." || version == ".." || version.find('/') != std::string::npos ||
      version.find('\\') != std::string::npos || version.find('\0') != std::string::npos)
    throw InvalidArgument("model version '" + version + "' is not a directory name");
  const fs::path dir = fs::path(root_) / version;
  if (!version_manifest(dir))
    throw NotFound("model version '" + version + "' not found under " + root_);

  std::lock_guard<std::mutex> load_lock(load_mu_);
  {  // someone may have loaded it while we waited
    std::lock_guard<std::mutex> lock(mu_);
    auto it = loaded_.find(version);
    if (it != loaded_.end())
      if (auto m = it->second.lock()) return m;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto model = std::make_shared<LoadedModel>();
  model->version = version;
  model->dir = dir.string();
  try {
    model->generator = load_native_generator(model->dir, /*joint_limits=*/true, max_batch_);
  } catch (const std::exception& e) {
    throw FailedPrecondition("model version '" + version + "' does not load: " + e.what());
  }
  const ModelInfo& info = model->info();
  // One all-zero frame: the reader wants a MOTION section; only the skeleton is kept.
  std::string bvh = info.bvh_hierarchy;
  if (!bvh.empty() && bvh.back() != '\n') bvh += '\n';
  bvh += "MOTION\nFrames: 1\nFrame Time: 0.0333333\n";
  for (size_t i = 0; i < info.channel_names.size(); ++i) bvh += i ? " 0" : "0";
  bvh += '\n';
  try {
    model->skeleton =
        parse_bvh(bvh, version + " hierarchy", info.unit_metres > 0 ? info.unit_metres : 0.01)
            .skeleton;
  } catch (const std::exception& e) {
    throw FailedPrecondition("model version '" + version + "' has a bad hierarchy: " + e.what());
  }

  // Warm-up: the first forward passes allocate and pick kernels; pay that before serving.
  std::vector<SessionState> states;
  std::mt19937_64 rng(1);
  for (int i = 0; i < warmup_batch_; ++i)
    states.push_back(model->generator->start(Seed{}, rng(), 1.0f, info.default_style,
                                             OutputFormat::kChannels));
  std::vector<SessionState*> ptrs;
  for (auto& s : states) ptrs.push_back(&s);
  std::vector<std::vector<float>> out;
  for (int i = 0; i < 3; ++i) model->generator->step(ptrs, out);

  model->metrics = metrics_;
  if (metrics_) metrics_->model_loaded(version, info.variant);
  spdlog::info("model {} loaded from {} ({}, {} joints, {} fps) in {:.0f} ms", version,
               model->dir, info.variant, info.joint_names.size(), info.fps,
               std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                   .count());
  std::lock_guard<std::mutex> lock(mu_);
  loaded_[version] = model;
  return model;
}

std::string ModelRegistry::activate(const std::string& version) {
  auto model = get(version);
  std::string previous;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (active_) previous = active_->version;
    active_ = model;
  }
  if (metrics_) metrics_->model_activated(version);
  spdlog::info("model {} active (was {})", version, previous.empty() ? "none" : previous);
  return previous;
}

}  // namespace motion::server
