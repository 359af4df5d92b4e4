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

// The buffers of one step in flight: the network's workspace and the batch's packed inputs.
struct StepBuffers {
  StepBuffers(const NativeNet& net, int max_batch) : ws(net, max_batch) {
    const size_t B = max_batch, D = net.shape.dim;
    for (std::vector<float>* v : {&cur, &prev, &style, &next}) v->assign(B * D, 0.0f);
    eps.assign(B * net.config.step_latent(), 0.0f);
    hidden.assign(B * std::max(net.config.state_size(), 1), 0.0f);
  }
  NativeWorkspace ws;
  std::vector<float> cur, prev, style, eps, hidden, next;
};

// Larger batches run the network this many samples at a time: a layer's activations then stay
// nearer the core (the largest, the last transposed convolution's 96 x 33 taps per sample, is
// 1.6 MB at 128 samples, 3.2 MB at 256), and a batch of 256 stepped 2% faster in two halves
// (chunks of 64: the same).
constexpr int kChunk = 128;

// Steps from several threads (the server's step loops) run side by side, each on buffers of its
// own: a step takes a free set, or makes one when all are in use (so a new set is allocated only
// when more steps than ever before run at once), and gives it back.
class NativeGenerator : public GeneratorBase {
 public:
  NativeGenerator(ModelSpec spec, bool joint_limits, int max_batch, bool filters)
      : GeneratorBase(std::move(spec), joint_limits, filters), net_(load_net(this->spec())),
        max_batch_(std::min(checked_native_batch(max_batch, "native generator"), kChunk)) {
    free_.push_back(std::make_unique<StepBuffers>(net_, max_batch_));
  }

  void step(const std::vector<SessionState*>& states,
            std::vector<std::vector<float>>& out) const override {
    out.resize(states.size());
    std::unique_ptr<StepBuffers> buffers = take();
    StepBuffers& s = *buffers;
    const int64_t D = net_.shape.dim, H = net_.config.state_size();
    for (size_t begin = 0; begin < states.size(); begin += max_batch_) {
      const int B = static_cast<int>(std::min<size_t>(max_batch_, states.size() - begin));
      for (int b = 0; b < B; ++b)
        gather(*states[begin + b], b, s.cur.data(), s.prev.data(), s.style.data(), s.eps.data(),
               s.hidden.data());
      native_forward(net_, s.ws, B, s.cur.data(), s.prev.data(), s.style.data(), s.eps.data(),
                     s.hidden.data(), s.next.data());
      for (int b = 0; b < B; ++b)
        finish(*states[begin + b], s.next.data() + b * D, s.hidden.data() + b * H, out[begin + b]);
    }
    const std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(buffers));
  }

 private:
  std::unique_ptr<StepBuffers> take() const {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        std::unique_ptr<StepBuffers> b = std::move(free_.back());
        free_.pop_back();
        return b;
      }
    }
    return std::make_unique<StepBuffers>(net_, max_batch_);
  }

  NativeNet net_;
  const int max_batch_;
  mutable std::mutex mutex_;
  mutable std::vector<std::unique_ptr<StepBuffers>> free_;
};

}  // namespace

std::unique_ptr<Generator> load_native_generator(const std::string& model_dir, bool joint_limits,
                                                 int max_batch, bool filters) {
  return std::make_unique<NativeGenerator>(read_model_spec(model_dir), joint_limits, max_batch, filters);
}

}  // namespace motion
