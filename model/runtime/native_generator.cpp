#include "model/runtime/native_generator.h"

#include <algorithm>
#include <filesystem>
#include <mutex>

#include "model/data/error.h"
#include "model/generate/generator_base.h"
#include "model/runtime/native_net.h"

namespace motion {

namespace {

NativeNet load_net(const ModelSpec& spec) {
  const std::string manifest = (std::filesystem::path(spec.dir) / "manifest.json").string();
  if (!spec.manifest.contains("native_weights"))
    throw NotFound(manifest + ": no 'native_weights' entry (write one with motion-train export " +
                   spec.dir + ")");
  const auto& entry = spec.manifest.at("native_weights");
  if (!entry.is_object() || !entry.contains("file") || !entry.at("file").is_string() ||
      !entry.contains("crc32") || !entry.at("crc32").is_string())
    throw ParseError(manifest + ": 'native_weights' needs string fields 'file' and 'crc32'");
  const std::string file = entry.at("file").get<std::string>();
  if (file.empty() || file.find('/') != std::string::npos || file == "..")
    throw ParseError(manifest + ": native_weights.file '" + file + "' is not a file name in the model directory");
  const std::string path = (std::filesystem::path(spec.dir) / file).string();
  if (!std::filesystem::exists(path))
    throw NotFound(path + ": missing (write it with motion-train export " + spec.dir + ")");
  const std::string bytes = read_file_bytes(path);
  const std::string crc = crc32_hex(crc32_of(bytes)), expected = entry.at("crc32").get<std::string>();
  if (crc != expected)
    throw ParseError(path + ": CRC-32 " + crc + " does not match the manifest's " + expected +
                     " (file changed or corrupt)");
  return make_native_net(spec.train.model, PoseShape::make(spec.layout.joint_of, spec.normalizer.constant),
                         decode_native_weights(bytes, path), path);
}

class NativeGenerator : public GeneratorBase {
 public:
  NativeGenerator(ModelSpec spec, bool joint_limits, int max_batch, bool filters)
      : GeneratorBase(std::move(spec), joint_limits, filters), net_(load_net(this->spec())),
        ws_(net_, max_batch) {
    const size_t B = max_batch, D = net_.shape.dim;
    for (std::vector<float>* v : {&cur_, &prev_, &style_, &next_}) v->assign(B * D, 0.0f);
    eps_.assign(B * net_.config.latent, 0.0f);
    hidden_.assign(B * std::max(net_.config.state_size(), 1), 0.0f);
  }

  void step(const std::vector<SessionState*>& states,
            std::vector<std::vector<float>>& out) const override {
    out.resize(states.size());
    const std::lock_guard<std::mutex> lock(mutex_);  // one workspace: one step at a time
    const int64_t D = net_.shape.dim, H = net_.config.state_size();
    for (size_t begin = 0; begin < states.size(); begin += ws_.max_batch) {
      const int B = static_cast<int>(std::min<size_t>(ws_.max_batch, states.size() - begin));
      for (int b = 0; b < B; ++b)
        gather(*states[begin + b], b, cur_.data(), prev_.data(), style_.data(), eps_.data(),
               hidden_.data());
      native_forward(net_, ws_, B, cur_.data(), prev_.data(), style_.data(), eps_.data(),
                     hidden_.data(), next_.data());
      for (int b = 0; b < B; ++b)
        finish(*states[begin + b], next_.data() + b * D, hidden_.data() + b * H, out[begin + b]);
    }
  }

 private:
  NativeNet net_;
  mutable std::mutex mutex_;
  mutable NativeWorkspace ws_;
  mutable std::vector<float> cur_, prev_, style_, eps_, hidden_, next_;
};

}  // namespace

std::unique_ptr<Generator> load_native_generator(const std::string& model_dir, bool joint_limits,
                                                 int max_batch, bool filters) {
  return std::make_unique<NativeGenerator>(read_model_spec(model_dir), joint_limits, max_batch, filters);
}

}  // namespace motion
