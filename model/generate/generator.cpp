// The torch implementation of the Generator interface: one batched forward pass per step.
#include "model/generate/generator.h"

#include <algorithm>
#include <filesystem>

#include <torch/torch.h>

#include "model/data/error.h"
#include "model/generate/generator_base.h"
#include "model/net/motion_vae.h"
#include "model/net/module_io.h"

namespace motion {

namespace {

class TorchGenerator : public GeneratorBase {
 public:
  TorchGenerator(ModelSpec spec, int threads, bool joint_limits, bool filters)
      : GeneratorBase(std::move(spec), joint_limits, filters), threads_(threads) {
    if (threads < 1 || threads > 256)
      throw InvalidArgument("generator threads " + std::to_string(threads) + " out of range [1, 256]");
    at::set_num_threads(threads_);
    const ModelSpec& s = this->spec();
    vae_ = MotionVae(s.train.model, PoseShape::make(s.layout.joint_of, s.normalizer.constant));
    load_module((std::filesystem::path(s.dir) / "weights.pt").string(), *vae_, "vae");
    vae_->eval();
  }

  void step(const std::vector<SessionState*>& states,
            std::vector<std::vector<float>>& out) const override {
    out.resize(states.size());
    if (states.empty()) return;
    const int64_t B = static_cast<int64_t>(states.size()), D = spec().layout.dim();
    const int64_t L = spec().train.model.step_latent(), H = vae_->state_size();
    std::vector<float> cur(B * D), prev(B * D), style(B * D), eps(B * L), hidden(B * std::max<int64_t>(H, 1));
    for (int64_t b = 0; b < B; ++b)
      gather(*states[b], b, cur.data(), prev.data(), style.data(), eps.data(), hidden.data());
    if (at::get_num_threads() != threads_) at::set_num_threads(threads_);
    c10::InferenceMode guard;
    auto tensor = [](std::vector<float>& v, int64_t rows, int64_t cols) {
      return torch::from_blob(v.data(), {rows, cols});
    };
    auto result = vae_->forward(tensor(cur, B, D), tensor(prev, B, D), tensor(style, B, D),
                                tensor(eps, B, L), H > 0 ? tensor(hidden, B, H) : torch::Tensor());
    auto next = result.next.contiguous();
    torch::Tensor h = H > 0 ? result.hidden.contiguous() : torch::Tensor();
    for (int64_t b = 0; b < B; ++b)
      finish(*states[b], next.data_ptr<float>() + b * D,
             H > 0 ? h.data_ptr<float>() + b * H : hidden.data(), out[b]);
  }

 private:
  int threads_;
  mutable MotionVae vae_{nullptr};  // forward() is not const in libtorch; eval-mode forward mutates nothing
};

}  // namespace

std::unique_ptr<Generator> load_generator(const std::string& model_dir, int threads,
                                          bool joint_limits, bool filters) {
  return std::make_unique<TorchGenerator>(read_model_spec(model_dir), threads, joint_limits, filters);
}

}  // namespace motion
