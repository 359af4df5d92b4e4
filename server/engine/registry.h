#pragma once
// The model registry: one directory per version under a models root. Versions load on first
// use (on the native engine, model/runtime) and stay loaded while the active pointer or any
// session holds them.
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "model/data/skeleton.h"
#include "model/generate/generator.h"

namespace motion::server {

class Metrics;

// A loaded, warmed-up version. Sessions hold it by shared_ptr for their whole life.
struct LoadedModel {
  std::string version;
  std::string dir;
  std::unique_ptr<Generator> generator;
  Skeleton skeleton;                  // parsed from info().bvh_hierarchy, for BVH output
  std::atomic<int64_t> sessions{0};   // running sessions on this version
  Metrics* metrics = nullptr;

  const ModelInfo& info() const { return generator->info(); }
  ~LoadedModel();
};

struct VersionStatus {
  std::string version;
  bool active = false;
  std::shared_ptr<LoadedModel> loaded;  // null when not in memory
  // From its manifest, loaded or not (list()); empty when the manifest does not say.
  std::vector<DataSource> data_sources;
};

class ModelRegistry {
 public:
  // `max_batch`: the largest step the engine's buffers are sized for (the scheduler's batch);
  // `warmup_batch`: states per warm-up step after loading. The engine's matrix products run on
  // the step thread that calls them (OpenBLAS, where the engine uses it, is set to one thread):
  // a server uses its cores through the scheduler's step loops.
  ModelRegistry(std::string root, int max_batch, int warmup_batch, Metrics* metrics);

  // Version directories (those holding a manifest.json), sorted, rescanned on each call.
  // A manifest that does not say what its data are lists without sources; get() names why.
  std::vector<VersionStatus> list() const;
  // "" = the active version. Throws InvalidArgument (not a plain directory name), NotFound
  // (no such version; no active version yet), FailedPrecondition (the directory fails to load,
  // e.g. it has no native weights file).
  std::shared_ptr<LoadedModel> get(const std::string& version);
  // Loads (if needed) and makes `version` the active one; returns the previous active version.
  std::string activate(const std::string& version);
  std::shared_ptr<LoadedModel> active() const;
  const std::string& root() const { return root_; }

 private:
  std::shared_ptr<LoadedModel> load(const std::string& version);

  std::string root_;
  int max_batch_;
  int warmup_batch_;
  Metrics* metrics_;
  mutable std::mutex mu_;       // guards active_ and loaded_
  std::mutex load_mu_;          // one load at a time, so a version never loads twice
  std::shared_ptr<LoadedModel> active_;
  std::map<std::string, std::weak_ptr<LoadedModel>> loaded_;
};

}  // namespace motion::server
