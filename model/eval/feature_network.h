#pragma once
// The motion feature network (Action2Motion's evaluator): a GRU classifier over windows of
// joint positions. 2 GRU layers of 128 -> Linear 128->30 with tanh (the feature FID and
// diversity use) -> Linear 30->labels. Stored like a model: a directory with manifest.json and
// weights.pt. Torch stays in the .cpp files.
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/eval/frechet.h"
#include "model/eval/pose_windows.h"

namespace motion::eval {

struct FeatureNetworkConfig {
  int joints = 31;
  int window = 32;        // frames at `fps`
  double fps = 30;
  int hidden = 128;
  int layers = 2;
  int feature_dim = 30;
  std::vector<std::string> labels;
  std::vector<std::string> joint_names;  // the skeleton the network was trained on
  WindowFrame frame;                     // root, hips and up axis used to normalise windows
};

class FeatureNetwork {
 public:
  // Fresh weights from torch's default initialisation under torch::manual_seed(seed).
  FeatureNetwork(const FeatureNetworkConfig& config, uint64_t seed);
  ~FeatureNetwork();
  FeatureNetwork(FeatureNetwork&&) noexcept;
  FeatureNetwork& operator=(FeatureNetwork&&) noexcept;

  // Reads dir/manifest.json and dir/weights.pt. Throws NotFound / ParseError naming the file.
  static FeatureNetwork load(const std::string& dir);
  // Writes weights.pt and manifest.json (the config plus `extra`, e.g. training metrics).
  void save(const std::string& dir, const nlohmann::json& extra) const;

  const FeatureNetworkConfig& config() const { return config_; }
  const nlohmann::json& manifest() const { return manifest_; }

  // Features (count x feature_dim) and predicted labels of windows of config().window frames,
  // evaluated in batches of `batch`. Throws InvalidArgument for windows of another shape.
  FeatureSet features(const WindowSet& windows, int batch = 256) const;
  std::vector<int> predict(const WindowSet& windows, int batch = 256) const;

  struct Impl;  // the torch module (feature_network_impl.h)
  Impl& impl() { return *impl_; }

 private:
  FeatureNetworkConfig config_;
  nlohmann::json manifest_;
  std::unique_ptr<Impl> impl_;
};

nlohmann::json to_json(const FeatureNetworkConfig& config);
FeatureNetworkConfig feature_network_config_from_json(const nlohmann::json& j);  // ParseError

}  // namespace motion::eval
