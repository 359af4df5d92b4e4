#include "model/eval/feature_network.h"

#include <filesystem>
#include <fstream>

#include "model/data/error.h"
#include "model/eval/feature_network_impl.h"

namespace motion::eval {
namespace fs = std::filesystem;

namespace {
constexpr const char* kFormat = "motion-evaluator";
constexpr int kFormatVersion = 1;
}  // namespace

nlohmann::json to_json(const FeatureNetworkConfig& c) {
  return {{"joints", c.joints},           {"window", c.window},
          {"fps", c.fps},                 {"hidden", c.hidden},
          {"layers", c.layers},           {"feature_dim", c.feature_dim},
          {"labels", c.labels},           {"joint_names", c.joint_names},
          {"root", c.frame.root},         {"left_hip", c.frame.left_hip},
          {"right_hip", c.frame.right_hip}, {"up_axis", c.frame.up_axis}};
}

FeatureNetworkConfig feature_network_config_from_json(const nlohmann::json& j) {
  FeatureNetworkConfig c;
  try {
    c.joints = j.at("joints").get<int>();
    c.window = j.at("window").get<int>();
    c.fps = j.at("fps").get<double>();
    c.hidden = j.at("hidden").get<int>();
    c.layers = j.at("layers").get<int>();
    c.feature_dim = j.at("feature_dim").get<int>();
    c.labels = j.at("labels").get<std::vector<std::string>>();
    c.joint_names = j.at("joint_names").get<std::vector<std::string>>();
    c.frame.root = j.at("root").get<int>();
    c.frame.left_hip = j.at("left_hip").get<int>();
    c.frame.right_hip = j.at("right_hip").get<int>();
    c.frame.up_axis = j.at("up_axis").get<int>();
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(std::string("evaluator config: ") + e.what());
  }
  auto bad = [](const std::string& what) { throw ParseError("evaluator config: " + what); };
  if (c.joints < 1 || c.joints > 1000) bad("joints out of range [1, 1000]");
  if (c.window < 2 || c.window > 10000) bad("window out of range [2, 10000]");
  if (c.hidden < 1 || c.hidden > 4096 || c.layers < 1 || c.layers > 8) bad("hidden/layers out of range");
  if (c.feature_dim < 1 || c.feature_dim > 4096) bad("feature_dim out of range");
  if (c.labels.size() < 2) bad("needs at least 2 labels");
  if (c.joint_names.size() != static_cast<size_t>(c.joints)) bad("joint_names size != joints");
  for (int idx : {c.frame.root, c.frame.left_hip, c.frame.right_hip})
    if (idx < -1 || idx >= c.joints) bad("root/hip joint index out of range");
  if (c.frame.up_axis < 0 || c.frame.up_axis > 2) bad("up_axis must be 0, 1 or 2");
  return c;
}

FeatureNetwork::FeatureNetwork(const FeatureNetworkConfig& config, uint64_t seed)
    : config_(config), impl_(std::make_unique<Impl>()) {
  if (config.labels.size() < 2)
    throw InvalidArgument("FeatureNetwork: needs at least 2 labels, got " + std::to_string(config.labels.size()));
  torch::manual_seed(seed);
  impl_->module = FeatureModule(config);
  manifest_ = {{"format", kFormat}, {"format_version", kFormatVersion}, {"config", to_json(config)}};
}

FeatureNetwork::~FeatureNetwork() = default;
FeatureNetwork::FeatureNetwork(FeatureNetwork&&) noexcept = default;
FeatureNetwork& FeatureNetwork::operator=(FeatureNetwork&&) noexcept = default;

FeatureNetwork FeatureNetwork::load(const std::string& dir) {
  const fs::path manifest_path = fs::path(dir) / "manifest.json", weights = fs::path(dir) / "weights.pt";
  std::ifstream in(manifest_path);
  if (!in) throw NotFound("evaluator: cannot open " + manifest_path.string());
  nlohmann::json manifest;
  try {
    manifest = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(manifest_path.string() + ": " + e.what());
  }
  if (manifest.value("format", "") != kFormat || manifest.value("format_version", 0) != kFormatVersion)
    throw ParseError(manifest_path.string() + ": not a " + kFormat + " v" +
                     std::to_string(kFormatVersion) + " manifest");
  FeatureNetworkConfig config;
  try {
    config = feature_network_config_from_json(manifest.at("config"));
  } catch (const std::exception& e) {
    throw ParseError(manifest_path.string() + ": " + e.what());
  }
  if (!fs::exists(weights)) throw NotFound("evaluator: missing " + weights.string());
  FeatureNetwork net(config, 0);
  try {
    torch::load(net.impl_->module, weights.string());
  } catch (const c10::Error& e) {
    throw ParseError(weights.string() + ": cannot load weights: " + e.what_without_backtrace());
  }
  net.impl_->module->eval();
  net.manifest_ = std::move(manifest);
  return net;
}

void FeatureNetwork::save(const std::string& dir, const nlohmann::json& extra) const {
  fs::create_directories(dir);
  torch::save(impl_->module, (fs::path(dir) / "weights.pt").string());
  nlohmann::json manifest = manifest_;
  manifest["config"] = to_json(config_);
  for (const auto& [key, value] : extra.items()) manifest[key] = value;
  const fs::path path = fs::path(dir) / "manifest.json", tmp = fs::path(dir) / "manifest.json.tmp";
  {
    std::ofstream out(tmp);
    out << manifest.dump(2) << "\n";
    if (!out) throw InvalidArgument("evaluator: cannot write " + tmp.string());
  }
  fs::rename(tmp, path);
}

torch::Tensor window_tensor(const WindowSet& w, int begin, int end) {
  const int64_t per = static_cast<int64_t>(w.length) * w.joints * 3;
  return torch::from_blob(const_cast<float*>(w.values.data()) + begin * per,
                          {end - begin, w.length, w.joints * 3}, torch::kFloat32)
      .clone();
}

namespace {
void check_shape(const FeatureNetworkConfig& c, const WindowSet& w) {
  if (w.count() > 0 && (w.length != c.window || w.joints != c.joints))
    throw InvalidArgument("feature network expects windows of " + std::to_string(c.window) +
                          " frames x " + std::to_string(c.joints) + " joints, got " +
                          std::to_string(w.length) + " x " + std::to_string(w.joints));
  if (w.values.size() != static_cast<size_t>(w.count()) * w.length * w.joints * 3)
    throw InvalidArgument("feature network: window values do not match the window count");
}
}  // namespace

FeatureSet FeatureNetwork::features(const WindowSet& windows, int batch) const {
  check_shape(config_, windows);
  torch::NoGradGuard no_grad;
  impl_->module->eval();
  FeatureSet out;
  out.dim = config_.feature_dim;
  out.values.reserve(static_cast<size_t>(windows.count()) * out.dim);
  for (int b = 0; b < windows.count(); b += batch) {
    const int e = std::min(windows.count(), b + batch);
    auto f = impl_->module->features(window_tensor(windows, b, e)).contiguous();
    out.values.insert(out.values.end(), f.data_ptr<float>(), f.data_ptr<float>() + f.numel());
  }
  return out;
}

std::vector<int> FeatureNetwork::predict(const WindowSet& windows, int batch) const {
  check_shape(config_, windows);
  torch::NoGradGuard no_grad;
  impl_->module->eval();
  std::vector<int> out;
  for (int b = 0; b < windows.count(); b += batch) {
    const int e = std::min(windows.count(), b + batch);
    auto p = impl_->module->logits(window_tensor(windows, b, e)).argmax(1).to(torch::kInt64).contiguous();
    for (int64_t i = 0; i < p.numel(); ++i) out.push_back(static_cast<int>(p.data_ptr<int64_t>()[i]));
  }
  return out;
}

}  // namespace motion::eval
