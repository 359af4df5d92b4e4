#include "model/runtime/native_net.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "model/data/error.h"
#include "model/data/features.h"

namespace motion {

namespace {

int down_length(int length) { return (length - 1) / 2 + 1; }  // k=3 s=2 p=1

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s;
  for (int64_t d : shape) s += (s.empty() ? "" : "x") + std::to_string(d);
  return s;
}

// Hands out the file's tensors by name and shape, remembering which were used.
class TensorSource {
 public:
  TensorSource(const std::vector<NativeTensor>& tensors, const std::string& where) : where_(where) {
    for (const NativeTensor& t : tensors)
      if (!by_name_.emplace(t.name, &t).second)
        throw ParseError(where + ": tensor " + t.name + " appears twice");
  }
  const std::vector<float>& take(const std::string& name, const std::vector<int64_t>& shape) {
    auto it = by_name_.find(name);
    if (it == by_name_.end())
      throw ParseError(where_ + ": missing tensor " + name + " (" + shape_text(shape) + ")");
    if (it->second->shape != shape)
      throw ParseError(where_ + ": tensor " + name + " has shape " + shape_text(it->second->shape) +
                       " but the manifest's model needs " + shape_text(shape) +
                       " (weights of another skeleton or config?)");
    used_.insert(name);
    return it->second->values;
  }
  void check_all_used() const {
    for (const auto& [name, t] : by_name_)
      if (!used_.count(name))
        throw ParseError(where_ + ": tensor " + name + " (" + shape_text(t->shape) +
                         ") is not part of the manifest's model");
  }
  // Linear (out, in) or convolution (out, in, k) as a matrix with k*in columns.
  Dense dense(const std::string& prefix, int out, int in, int kernel = 0) {
    Dense d;
    d.out = out;
    d.in = in * std::max(kernel, 1);
    d.weight = kernel ? take(prefix + ".weight", {out, in, kernel}) : take(prefix + ".weight", {out, in});
    d.bias = take(prefix + ".bias", {out});
    prepare_dense(d);
    return d;
  }

 private:
  std::string where_;
  std::map<std::string, const NativeTensor*> by_name_;
  std::set<std::string> used_;
};

NativeEncoder make_encoder(TensorSource& src, const ModelConfig& c, int in_channels, int positions) {
  const std::string prefix = "encoder";
  NativeEncoder e;
  int channels = in_channels, length = positions;
  for (int i = 0; i < 5; ++i) {
    const std::string down = prefix + ".down" + std::to_string(i);
    const int out = c.encoder_channels[i];
    e.down[i] = src.dense(down + ".conv", out, channels, 3);
    e.gamma[i] = src.take(down + ".norm.weight", {out});
    e.beta[i] = src.take(down + ".norm.bias", {out});
    channels = out;
    for (int k = 0; k < 3; ++k) {
      e.features[i][k] = src.dense(prefix + ".features" + std::to_string(i) + ".c" +
                                   std::to_string(k + 1), out, out, 1);
      e.features[i][k].leaky = k < 2;  // the third's activation follows the residual sum
    }
    length = down_length(length);
    e.channels[i] = channels;
    e.lengths[i] = length;
  }
  e.mu = src.dense(prefix + ".mu", c.latent, channels * length + c.control_size());
  e.logvar = src.dense(prefix + ".logvar", c.latent, channels * length + c.control_size());
  return e;
}

NativeDecoder make_decoder(TensorSource& src, const ModelConfig& c, int input_size, int width,
                           int positions, int style_size, int state_channels) {
  NativeDecoder d;
  d.state_channels = state_channels;
  int doublings = 0;
  for (int length = c.decoder_length; length < positions; length = 2 * length - 1) ++doublings;
  if (doublings > 6)
    throw ParseError("model config: decoder_length " + std::to_string(c.decoder_length) +
                     " cannot reach " + std::to_string(positions) + " positions");
  const auto& ch = c.decoder_channels;
  d.project = src.dense("decoder.project", ch[0] * c.decoder_length,
                        input_size + state_channels * positions);
  int length = c.decoder_length;
  for (int i = 0; i < 7; ++i) {
    const std::string block = "decoder.adaptive" + std::to_string(i);
    d.channels[i] = ch[i];
    d.lengths[i] = length;
    d.gamma[i] = src.take(block + ".gamma", {ch[i]});
    d.beta[i] = src.take(block + ".beta", {ch[i]});
    if (c.variant == Variant::kAdain) {
      d.style_row[i] = d.to_mu.out;
      for (auto [layer, name] : {std::pair{&d.to_mu, ".to_mu"}, std::pair{&d.to_sigma, ".to_sigma"}}) {
        const Dense one = src.dense(block + name, ch[i], style_size);
        layer->out += one.out;
        layer->in = one.in;
        layer->weight.insert(layer->weight.end(), one.weight.begin(), one.weight.end());
        layer->bias.insert(layer->bias.end(), one.bias.begin(), one.bias.end());
      }
    }
    d.conv[i] = src.dense(block + ".conv", ch[i], ch[i], 3);
    d.conv[i].leaky = true;
    if (i == 6) break;
    const std::string up = "decoder.up" + std::to_string(i);
    d.up_stride[i] = i >= 6 - doublings ? 2 : 1;
    if (d.up_stride[i] == 1) {
      d.up[i] = src.dense(up + ".conv", ch[i + 1], ch[i], 3);
      d.up[i].leaky = true;
    } else {
      // ConvTranspose1d stores (in, out, k); the taps matrix is (k*out, in).
      const std::vector<float>& w = src.take(up + ".up.weight", {ch[i], ch[i + 1], 3});
      Dense& taps = d.up[i];
      taps.out = 3 * ch[i + 1];
      taps.in = ch[i];
      taps.weight.resize(static_cast<size_t>(taps.out) * taps.in);
      for (int in = 0; in < ch[i]; ++in)
        for (int o = 0; o < ch[i + 1]; ++o)
          for (int k = 0; k < 3; ++k)
            taps.weight[(static_cast<size_t>(k) * ch[i + 1] + o) * ch[i] + in] = w[(in * ch[i + 1] + o) * 3 + k];
      taps.bias.assign(taps.out, 0.0f);
      prepare_dense(taps);
      d.up_bias[i] = src.take(up + ".up.bias", {ch[i + 1]});
      length = 2 * length - 1;
    }
  }
  d.head = src.dense("decoder.head", width, ch[6] + state_channels, 1);
  prepare_dense(d.to_mu);
  prepare_dense(d.to_sigma);
  return d;
}

// Per-sample floats of the largest signal and convolution-column buffers.
std::pair<size_t, size_t> buffer_sizes(const NativeNet& net) {
  const PoseShape& s = net.shape;
  size_t signal = static_cast<size_t>(3) * s.width * s.positions, col = 3 * signal;
  const NativeEncoder& e = net.encoder;
  for (int i = 0, length = s.positions; i < 5; length = e.lengths[i++]) {
    signal = std::max(signal, static_cast<size_t>(e.channels[i]) * e.lengths[i]);
    // im2col3's columns, or conv3's copy of the signal with a zero at each end of a row
    col = std::max({col, static_cast<size_t>(e.down[i].in) * e.lengths[i],
                    static_cast<size_t>(e.down[i].in / 3) * (length + 2)});
  }
  const NativeDecoder& d = net.decoder;
  for (int i = 0; i < 7; ++i) {
    signal = std::max(signal, static_cast<size_t>(d.channels[i]) * d.lengths[i]);
    col = std::max(col, static_cast<size_t>(3) * d.channels[i] * d.lengths[i]);
    if (i < 6) {
      const int next_length = d.up_stride[i] == 2 ? 2 * d.lengths[i] - 1 : d.lengths[i];
      signal = std::max(signal, static_cast<size_t>(d.channels[i + 1]) * next_length);
      col = std::max(col, static_cast<size_t>(d.up[i].out) * d.lengths[i]);
    }
  }
  col = std::max({col, static_cast<size_t>(d.project.out), static_cast<size_t>(e.mu.in)});
  signal = std::max(signal, static_cast<size_t>(d.channels[6] + d.state_channels) * s.positions);
  return {signal, col};
}

// The encoder on x (C_in, B*P) into mu and logvar (latent, B); its heads also read `extra_rows`
// inputs per sample (the control), column `extra` of row b at extra[b * stride].
void encode(const NativeEncoder& e, NativeWorkspace& ws, int B, const float* x, int positions,
            const float* extra, int extra_rows, int stride, float* mu, float* logvar) {
  float *a = ws.a.data(), *t1 = ws.b.data(), *t2 = ws.c.data();
  int length = positions;
  for (int i = 0; i < 5; ++i) {
    const int L = e.lengths[i], C = e.channels[i], n = B * L;
    conv3(e.down[i], x, B, length, 2, L, ws.col.data(), a);
    layer_norm_leaky(a, C, B, L, e.gamma[i].data(), e.beta[i].data(), ws.col.data());
    dense(e.features[i][0], a, n, t1);
    dense(e.features[i][1], t1, n, t2);
    dense(e.features[i][2], t2, n, t1);
    add_leaky(t1, a, C * n);
    x = t1;
    length = L;
  }
  // Flatten (C, B*L) to (C*L, B) as torch flattens (B, C, L).
  const int C = e.channels[4];
  float* flat = ws.col.data();
  for (int c = 0; c < C; ++c)
    for (int b = 0; b < B; ++b)
      for (int l = 0; l < length; ++l) flat[(c * length + l) * B + b] = x[(c * B + b) * length + l];
  for (int i = 0; i < extra_rows; ++i)
    for (int b = 0; b < B; ++b) flat[static_cast<size_t>(C * length + i) * B + b] = extra[b * stride + i];
  dense(e.mu, flat, B, mu);
  dense(e.logvar, flat, B, logvar);
}

// Equations 3-4 of the (bounded) style input into style_mu, style_sigma (S, B). The per-joint
// statistics are E[x] and E[x^2] - E[x]^2, the way PosePacker::stats computes them (products
// with the averaging matrix): for a joint whose features are all equal (style "ones") the
// variance is rounding noise, so only the same sums give torch's sigma (a two-pass variance gave
// 1.2e-4 relative differences).
// With FMA std::fma is one instruction (else a libm call per feature); no other product is fused,
// or E[x^2] - E[x]^2 of a constant joint is no longer torch's rounding noise.
__attribute__((target_clones("fma", "default"), optimize("fp-contract=off")))
void style_stats(const NativeNet& net, NativeWorkspace& ws, int B, const float* style) {
  const int D = net.shape.dim, J = net.shape.joints;
  const float bound = static_cast<float>(net.config.style_bound);
  float *x = ws.style.data(), *sq = x + static_cast<size_t>(B) * D;
  for (int b = 0; b < B; ++b)
    for (int d = 0; d < D; ++d) x[b * D + d] = style[b * D + d] * net.seen[d];
  if (bound > 0) soft_bound(x, B * D, bound);
  for (int i = 0; i < B * D; ++i) sq[i] = x[i] * x[i];
  if (net.config.style_stats == StyleStats::kPose) {
    for (int b = 0; b < B; ++b) {
      double sum = 0, var = 0;
      for (int d = 0; d < D; ++d) sum += x[b * D + d];
      const float mu = static_cast<float>(sum / D);
      for (int d = 0; d < D; ++d) var += (x[b * D + d] - mu) * (x[b * D + d] - mu);
      ws.style_mu[b] = mu;
      ws.style_sigma[b] = std::sqrt(std::max(static_cast<float>(var / D), 1e-12f));
    }
    return;
  }
  // The products' nonzero terms only: a fused multiply-add per feature of the joint, in feature
  // order (two SGEMM calls per step cost more at small batches; equality unchanged, 1.5e-7 to
  // 1.6e-6 as before).
  for (int b = 0; b < B; ++b)
    for (int j = 0; j < J; ++j) {
      const std::vector<int>& features = net.slots.features[j];
      const float inv = 1.0f / static_cast<float>(features.size());
      float m = 0, ex2 = 0;
      for (int d : features) {
        m = std::fma(x[b * D + d], inv, m);
        ex2 = std::fma(sq[b * D + d], inv, ex2);
      }
      ws.style_mu[j * B + b] = m;
      ws.style_sigma[j * B + b] = std::sqrt(std::max(ex2 - m * m, 1e-12f));
    }
}

void decode(const NativeNet& net, NativeWorkspace& ws, int B, float* out) {
  const NativeDecoder& d = net.decoder;
  const bool styled = net.config.variant == Variant::kAdain;
  float *x = ws.a.data(), *y = ws.b.data(), *col = ws.col.data();
  dense(d.project, ws.z.data(), B, col);
  const int C0 = d.channels[0], L0 = d.lengths[0], P = net.shape.positions;  // lengths[6] >= P
  for (int c = 0; c < C0; ++c)
    for (int b = 0; b < B; ++b)
      for (int l = 0; l < L0; ++l) x[(c * B + b) * L0 + l] = col[(c * L0 + l) * B + b];
  if (styled) {
    dense(d.to_mu, ws.style_mu.data(), B, ws.mu_hat.data());
    dense(d.to_sigma, ws.style_sigma.data(), B, ws.sigma_hat.data());
  }
  for (int i = 0; i < 7; ++i) {
    const int C = d.channels[i], L = d.lengths[i], n = B * L;
    const size_t row = static_cast<size_t>(d.style_row[i]) * B;
    adaptive_norm(x, C, B, L, d.gamma[i].data(), d.beta[i].data(),
                  styled ? ws.mu_hat.data() + row : nullptr,
                  styled ? ws.sigma_hat.data() + row : nullptr);
    // The last block's convolution only at the P positions the k=1 head reads (the crop after it
    // in torch): a third of its 65 positions were thrown away.
    conv3(d.conv[i], x, B, L, 1, i == 6 ? P : L, col, y);
    std::swap(x, y);
    if (i == 6) break;
    const int out = d.channels[i + 1];
    if (d.up_stride[i] == 1) {
      conv3(d.up[i], x, B, L, 1, L, col, y);
    } else {
      dense(d.up[i], x, n, col);
      transpose_conv3_gather_leaky(col, out, B, L, d.up_bias[i].data(), y);
    }
    std::swap(x, y);
  }
  // decoder_state: the packed state (C_in, B*P) read beside the last block's channels.
  std::copy_n(ws.input.data(), static_cast<size_t>(d.state_channels) * B * P,
              x + static_cast<size_t>(d.channels[6]) * B * P);
  dense(d.head, x, B * P, out);
}

}  // namespace

NativeNet make_native_net(const ModelConfig& config, const PoseShape& shape,
                          const std::vector<NativeTensor>& tensors, const std::string& where) {
  config.validate();
  NativeNet net;
  net.config = config;
  net.shape = shape;
  net.slots = pose_slots(shape);
  for (int slot : net.slots.unpack) {  // once here, not a division per feature and step
    net.unpack_channel.push_back(slot % shape.width);
    net.unpack_position.push_back(slot / shape.width);
  }
  net.seen.assign(shape.dim, 1.0f);
  if (config.root_path == RootMode::kOutput)
    std::fill_n(net.seen.begin() + FeatureLayout::kPathBegin, FeatureLayout::kPathSize, 0.0f);
  if (config.root_height == RootMode::kOutput) net.seen[FeatureLayout::kHeight] = 0;
  net.mask.assign(shape.modelled.begin(), shape.modelled.end());
  TensorSource src(tensors, where);
  const int in_channels = shape.width * (config.previous_pose ? 2 : 1);
  net.encoder = make_encoder(src, config, in_channels, shape.positions);
  int decoder_input = config.latent;
  if (config.recurrent()) {
    const int gates = (config.variant == Variant::kGru ? 3 : 4) * config.recurrent_hidden;
    const std::string cell = choice_name(config.variant);
    net.rnn_ih.out = net.rnn_hh.out = gates;
    net.rnn_ih.in = config.latent;
    net.rnn_hh.in = config.recurrent_hidden;
    net.rnn_ih.weight = src.take(cell + ".weight_ih", {gates, config.latent});
    net.rnn_hh.weight = src.take(cell + ".weight_hh", {gates, config.recurrent_hidden});
    net.rnn_ih.bias = src.take(cell + ".bias_ih", {gates});
    net.rnn_hh.bias = src.take(cell + ".bias_hh", {gates});
    prepare_dense(net.rnn_ih);
    prepare_dense(net.rnn_hh);
    decoder_input = config.recurrent_hidden;
  }
  net.decoder = make_decoder(src, config, decoder_input + config.control_size(), shape.width, shape.positions,
                             config.style_stats == StyleStats::kPose ? 1 : shape.joints,
                             config.decoder_state ? in_channels : 0);
  src.check_all_used();
  return net;
}

int checked_native_batch(int max_batch, const std::string& who) {
  if (max_batch < 1 || max_batch > kMaxNativeBatch)
    throw InvalidArgument(who + ": max batch " + std::to_string(max_batch) + " out of range [1, " +
                          std::to_string(kMaxNativeBatch) + "]");
  return max_batch;
}

NativeWorkspace::NativeWorkspace(const NativeNet& net, int max_batch_)
    : max_batch(checked_native_batch(max_batch_, "native workspace")) {
  const auto [signal, col_size] = buffer_sizes(net);
  const size_t B = static_cast<size_t>(max_batch);
  for (std::vector<float>* v : {&a, &b, &c}) v->assign(signal * B, 0.0f);
  col.assign(col_size * B, 0.0f);
  const ModelConfig& cfg = net.config;
  const size_t H = cfg.recurrent_hidden, D = net.shape.dim;
  input.assign(static_cast<size_t>(3) * net.shape.width * net.shape.positions * B, 0.0f);
  const size_t state_rows = static_cast<size_t>(net.decoder.state_channels) * net.shape.positions;
  z.assign((std::max<size_t>(cfg.latent, H) + cfg.control_size() + state_rows) * B, 0.0f);
  eps.assign(cfg.latent * B, 0.0f);
  logvar.assign(cfg.latent * B, 0.0f);
  hidden.assign(H * B, 0.0f);
  cell.assign(H * B, 0.0f);
  const size_t J = net.shape.joints;
  gi.assign(4 * H * B, 0.0f);  // the recurrent cell's gates (gru 3H, lstm 4H)
  gh.assign(4 * H * B, 0.0f);
  style.assign(2 * D * B, 0.0f);
  style_mu.assign(J * B, 0.0f);
  style_sigma.assign(J * B, 0.0f);
  const size_t rows = std::max(net.decoder.to_mu.out, 1);
  mu_hat.assign(rows * B, 0.0f);
  sigma_hat.assign(rows * B, 0.0f);
}

void native_forward(const NativeNet& net, NativeWorkspace& ws, int B, const float* cur,
                    const float* prev, const float* style, const float* eps, float* hidden,
                    float* next) {
  const ModelConfig& cfg = net.config;
  const int D = net.shape.dim, W = net.shape.width, P = net.shape.positions, L = cfg.latent,
            E = cfg.step_latent();
  // Pack x_t (and x_t - x_t-1) into (C_in, B*P).
  const int planes = cfg.previous_pose ? 2 : 1;
  for (int plane = 0; plane < planes; ++plane)
    for (int w = 0; w < W; ++w)
      for (int b = 0; b < B; ++b)
        for (int p = 0; p < P; ++p) {
          const int d = net.slots.pack[p * W + w];
          float v = 0;
          if (d < D) {
            v = cur[b * D + d] * net.seen[d];
            if (plane == 1) v -= prev[b * D + d] * net.seen[d];
          }
          ws.input[((plane * W + w) * B + b) * P + p] = v;
        }
  // The latent sample z (L, B): the posterior's mu + sigma * eps.
  float* z = ws.eps.data();
  const int conditions = cfg.control_size();  // eps's columns after z's noise
  encode(net.encoder, ws, B, ws.input.data(), P, eps + L, conditions, E, z,
         ws.logvar.data());
  for (int i = 0; i < L; ++i)
    for (int b = 0; b < B; ++b)
      z[i * B + b] += std::exp(0.5f * ws.logvar[i * B + b]) * eps[b * E + i];
  // The recurrent cell turns z into the decoder input (its hidden state); state (B, S) is [h, c].
  int rows = L;
  if (cfg.recurrent()) {
    const int H = cfg.recurrent_hidden, S = cfg.state_size();
    for (int i = 0; i < H; ++i)
      for (int b = 0; b < B; ++b) {
        ws.hidden[i * B + b] = hidden[b * S + i];
        if (S > H) ws.cell[i * B + b] = hidden[b * S + H + i];
      }
    dense(net.rnn_ih, z, B, ws.gi.data());
    dense(net.rnn_hh, ws.hidden.data(), B, ws.gh.data());
    if (cfg.variant == Variant::kGru)
      gru_update(ws.gi.data(), ws.gh.data(), H, B, ws.hidden.data());
    else
      lstm_update(ws.gi.data(), ws.gh.data(), H, B, ws.hidden.data(), ws.cell.data());
    for (int i = 0; i < H; ++i)
      for (int b = 0; b < B; ++b) {
        hidden[b * S + i] = ws.hidden[i * B + b];
        if (S > H) hidden[b * S + H + i] = ws.cell[i * B + b];
      }
    z = ws.hidden.data();
    rows = H;
  }
  std::copy_n(z, rows * B, ws.z.data());
  // The control after z (or the recurrent state), as torch concatenates them.
  for (int i = 0; i < conditions; ++i)
    for (int b = 0; b < B; ++b) ws.z[static_cast<size_t>(rows + i) * B + b] = eps[b * E + L + i];
  rows += conditions;
  // decoder_state: the packed state flattened after z, (c, p) -> row c * P + p as torch flattens.
  for (int c = 0; c < net.decoder.state_channels; ++c)
    for (int b = 0; b < B; ++b)
      for (int p = 0; p < P; ++p)
        ws.z[static_cast<size_t>(rows + c * P + p) * B + b] = ws.input[(c * B + b) * P + p];
  style_stats(net, ws, B, style);
  float* delta = ws.c.data();  // decode() uses a, b and col
  decode(net, ws, B, delta);
  // Unpack (W, B*P) to (B, D); residual: x_t+1 = x_t + delta.
  for (int b = 0; b < B; ++b)
    for (int d = 0; d < D; ++d) {
      const float v = delta[(net.unpack_channel[d] * B + b) * P + net.unpack_position[d]];
      next[b * D + d] = (cfg.residual ? cur[b * D + d] * net.seen[d] + v : v) * net.mask[d];
    }
}

}  // namespace motion
