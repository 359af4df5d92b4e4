#pragma once
// The network's layers as free functions over preallocated float buffers (torch-free). A signal
// of C channels over L positions for B samples is stored channel-major, (C, B*L): row c holds
// sample b's positions at columns b*L .. b*L+L-1, so every layer is one matrix product over all
// samples and positions. Vectors (B samples of N features) are (N, B).
#include <cstddef>
#include <new>
#include <vector>

namespace motion {

// Storage on 64-byte boundaries: a 16-float load that straddles two cache lines costs two.
template <class T>
struct CacheLineAllocator {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  CacheLineAllocator() = default;
  template <class U>
  CacheLineAllocator(const CacheLineAllocator<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) { ::operator delete(p, kAlign); }
  template <class U>
  bool operator==(const CacheLineAllocator<U>&) const { return true; }
};

// A Linear layer or a convolution flattened to a matrix: out rows, in columns (in = channels *
// kernel for a convolution, index channel*kernel + tap as torch stores it).
struct Dense {
  int out = 0, in = 0;
  std::vector<float> weight;  // (out, in) row-major
  std::vector<float> bias;    // out
  bool leaky = false;         // LeakyReLU (slope 0.2) applied as the output is stored
  // W transposed for the kernels, out rounded up to kDenseBlock: in blocks of 64 outputs, each
  // block's inputs one after another (native_layers.cpp, weight_rows).
  std::vector<float, CacheLineAllocator<float>> weight_t;
  std::vector<float, CacheLineAllocator<float>> bias_t;  // bias, zeros to the same padding
};

// Columns below which dense() uses its own kernel instead of SGEMM, which packs W on every call
// (batch 1 and 16 run 2-3x faster with it; docs/PERFORMANCE.md).
inline constexpr int kSmallDenseColumns = 64;
inline constexpr int kDenseBlock = 16;
// Fills weight_t from weight (called once the weights are final).
void prepare_dense(Dense& layer);

// y (out, n) = W x (in, n) + b.
void dense(const Dense& layer, const float* x, int n, float* y);
// y (out, B*Lout) = a k=3, padding 1 convolution of x (C, B*L) with `stride`: a product over
// im2col3's columns. The AVX-512 kernels read them from the signal itself (large n) or from a copy
// of it with a zero at each end of a row (small n); `col` holds that copy or the columns, so it
// needs max(3C*B*Lout, C*B*(L+2)) floats.
void conv3(const Dense& layer, const float* x, int batch, int length, int stride, int out_length,
           float* col, float* y);
// Columns of a k=3, padding 1 convolution with `stride`: col (3C, B*Lout) from x (C, B*L).
void im2col3(const float* x, int channels, int batch, int length, int stride, int out_length,
             float* col);
// ConvTranspose1d k=3 s=2 p=1 from its taps' products t (3*out, B*L) (tap-major, as dense()
// computes them with the weight reordered at load) to y (out, B*(2L-1)), bias added, then
// LeakyReLU.
void transpose_conv3_gather_leaky(const float* t, int out, int batch, int length, const float* bias,
                            float* y);
void leaky_relu(float* x, int n);  // slope 0.2
// x = bound * tanh(x / bound), in place; on AVX-512 through a vectorised tanh within 3 float
// ulps of std::tanh (Cephes' tanhf: an odd polynomial below 0.625, 1 - 2 / (exp(2|x|) + 1) above).
void soft_bound(float* x, int n, float bound);
void add_leaky(float* x, const float* residual, int n);  // x = LeakyReLU(x + residual)
// GroupNorm with one group: per sample over all C*L values, eps 1e-5, then per-channel affine,
// then LeakyReLU. scratch: 2*B*L floats.
void layer_norm_leaky(float* x, int channels, int batch, int length, const float* gamma,
                const float* beta, float* scratch);
// Equation 7: per sample and channel over positions, (h - mean) / (sd + 1e-5) * gamma + beta,
// then, when mu_hat and sigma_hat (C, B) are given, sigma_hat * that + mu_hat.
void adaptive_norm(float* h, int channels, int batch, int length, const float* gamma,
                   const float* beta, const float* mu_hat, const float* sigma_hat);
// torch.nn.GRUCell / LSTMCell from gate pre-activations gi = W_ih x + b_ih and gh = W_hh h + b_hh
// ((3H, B) r z n, (4H, B) i f g o). h and c (H, B) are updated in place.
void gru_update(const float* gi, const float* gh, int hidden, int batch, float* h);
void lstm_update(const float* gi, const float* gh, int hidden, int batch, float* h, float* c);

}  // namespace motion
