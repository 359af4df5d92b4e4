#pragma once
// The paper's network for inference without torch: the weights of every layer a generator step
// runs, checked against the model config at load, and one batched forward pass over buffers
// preallocated for `max_batch` samples, so a step allocates nothing.
#include <array>
#include <string>
#include <vector>

#include "model/net/model_config.h"
#include "model/net/pose_shape.h"
#include "model/runtime/native_layers.h"
#include "model/runtime/native_weights.h"

namespace motion {

struct NativeEncoder {
  std::array<Dense, 5> down;                // k=3 s=2 convolutions
  std::array<std::vector<float>, 5> gamma, beta;  // their layer norms
  std::array<std::array<Dense, 3>, 5> features;   // k=1 convolutions
  std::array<int, 5> channels{}, lengths{};
  Dense mu, logvar;
};

struct NativeDecoder {
  Dense project;
  std::array<int, 7> channels{}, lengths{};
  std::array<std::vector<float>, 7> gamma, beta;
  // Variant adain: every block's to_mu (to_sigma) stacked into one layer, block i's rows from
  // style_row[i], so a step runs two products for all seven blocks.
  Dense to_mu, to_sigma;
  std::array<int, 7> style_row{};
  std::array<Dense, 7> conv;                // k=3 p=1
  std::array<int, 6> up_stride{};
  std::array<Dense, 6> up;                  // stride 1: k=3 conv; stride 2: taps (3*out, in)
  std::array<std::vector<float>, 6> up_bias;  // stride 2: bias added after the tap gather
  Dense head;
  int state_channels = 0;  // decoder_state: the packed state's channels read by project and head
};

struct NativeNet {
  ModelConfig config;
  PoseShape shape;
  PoseSlots slots;
  std::vector<int> unpack_channel, unpack_position;  // D: slots.unpack as (channel, position)
  std::vector<float> seen;   // D: 1 for the features the network reads
  std::vector<float> mask;   // D: 1 for modelled features
  NativeEncoder encoder;
  Dense rnn_ih, rnn_hh;      // gru (3H) / lstm (4H)
  NativeDecoder decoder;
};

// Builds the network from the tensors of a weights file, named as torch names the parameters.
// A ParseError starting with `where` names a tensor that is missing, has another shape than the
// config needs, or is not part of the model.
NativeNet make_native_net(const ModelConfig& config, const PoseShape& shape,
                          const std::vector<NativeTensor>& tensors, const std::string& where);

inline constexpr int kMaxNativeBatch = 65536;  // a larger workspace would be a giant allocation
// max_batch if in [1, kMaxNativeBatch], else InvalidArgument naming `who`.
int checked_native_batch(int max_batch, const std::string& who);

// Scratch memory of forward(), sized once for up to max_batch samples (1 to kMaxNativeBatch).
struct NativeWorkspace {
  explicit NativeWorkspace(const NativeNet& net, int max_batch);
  int max_batch;
  std::vector<float> a, b, c, col;         // signals (C, B*L) and convolution columns
  std::vector<float> input, z, eps, logvar, hidden, cell, gi, gh, style, style_mu, style_sigma;
  // style: the bounded style input and its square, (B, D) each
  std::vector<float> mu_hat, sigma_hat;    // (sum of the blocks' C, B)
};

// One generator step for B <= ws.max_batch samples: cur, prev, style (B, D), eps (B, step_latent:
// z's noise then the session code),
// hidden (B, state_size) in; next (B, D) and hidden (updated in place) out. Same result as
// MotionVaeImpl::forward at inference.
void native_forward(const NativeNet& net, NativeWorkspace& ws, int B, const float* cur,
                    const float* prev, const float* style, const float* eps, float* hidden,
                    float* next);

}  // namespace motion
