#include "model/runtime/native_layers.h"

#include <algorithm>
#include <cmath>

#include <cblas.h>
// GCC 12's AVX-512 intrinsics warn -Wmaybe-uninitialized inside their own header (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include "model/data/cpu.h"

namespace motion {

namespace {

// weight_t holds W transposed in blocks of kWeightBlock outputs (the last one as wide as the padding
// leaves), each block input by input, so a kernel working on a block reads its weights as one
// sequential stream (rows of the whole padded width were a stride per input).
constexpr int kWeightBlock = 64;
// The block holding output o0 starts at its first output times `in`; its inputs are block_width apart.
int block_width(int padded, int o0) { return std::min(kWeightBlock, padded - o0 / kWeightBlock * kWeightBlock); }
size_t weight_index(int in, int padded, int o0, int i) {
  const int b0 = o0 / kWeightBlock * kWeightBlock;
  return static_cast<size_t>(b0) * in + static_cast<size_t>(i) * block_width(padded, o0) + (o0 - b0);
}
struct WeightRows {
  const float* at;  // input i's weight for output o0
  int step;         // to the next input's
};
WeightRows weight_rows(const Dense& layer, int padded, int o0, int i) {
  return {layer.weight_t.data() + weight_index(layer.in, padded, o0, i), block_width(padded, o0)};
}

}  // namespace

void prepare_dense(Dense& layer) {
  const int padded = (layer.out + kDenseBlock - 1) / kDenseBlock * kDenseBlock;
  layer.weight_t.assign(static_cast<size_t>(layer.in) * padded, 0.0f);
  layer.bias_t.assign(padded, 0.0f);
  std::copy(layer.bias.begin(), layer.bias.end(), layer.bias_t.begin());
  for (int o = 0; o < layer.out; ++o)
    for (int i = 0; i < layer.in; ++i)
      layer.weight_t[weight_index(layer.in, padded, o, i)] = layer.weight[static_cast<size_t>(o) * layer.in + i];
}

namespace {

const bool kAvx512 = cpu_has_avx512();

// Lanes [from, to) of a 16-float vector as a mask, clamped to the vector (none when to <= from).
__mmask16 lanes(int from, int to) {
  from = std::max(from, 0), to = std::min(to, 16);
  return static_cast<__mmask16>(to <= from ? 0u : ((1u << to) - 1) & ~((1u << from) - 1));
}

// Vectors of W floats, unaligned (the AVX2 and SSE kernels; AVX-512's are intrinsics below).
typedef float V8 __attribute__((vector_size(32), aligned(4)));
typedef float V4 __attribute__((vector_size(16), aligned(4)));

// Columns j0 .. j0+C-1 of outputs o0 .. o0+H*W-1, accumulated in K x C x H registers while the
// inputs stream past; with K = 2 even and odd inputs sum apart, so a block with few columns
// still has enough independent multiply-add chains to hide their latency.
template <class V, int H, int C, int K>
__attribute__((always_inline)) inline void dense_block(const Dense& layer, int padded, const float* x, int n,
                                                       int o0, int j0, float* y) {
  constexpr int W = sizeof(V) / sizeof(float);
  V acc[K][C][H] = {};
  auto step = [&](int k, int i) __attribute__((always_inline)) {
    const float* wi = weight_rows(layer, padded, o0, i).at;
    V w[H];
    // memcpy: a template's V is the bare vector type, which loses the typedef's 4-byte alignment.
    for (int h = 0; h < H; ++h) __builtin_memcpy(&w[h], wi + h * W, sizeof(V));
    const float* xi = x + static_cast<size_t>(i) * n + j0;
    for (int j = 0; j < C; ++j)
      for (int h = 0; h < H; ++h) acc[k][j][h] += xi[j] * w[h];
  };
  int i = 0;
  for (; i + K <= layer.in; i += K)
    for (int k = 0; k < K; ++k) step(k, i + k);
  for (; i < layer.in; ++i) step(0, i);
  for (int k = 1; k < K; ++k)
    for (int j = 0; j < C; ++j)
      for (int h = 0; h < H; ++h) acc[0][j][h] += acc[k][j][h];
  const int outs = std::min(H * W, layer.out - o0);
  for (int o = 0; o < outs; ++o)
    for (int j = 0; j < C; ++j) {
      const float v = acc[0][j][o / W][o % W] + layer.bias[o0 + o];
      y[static_cast<size_t>(o0 + o) * n + j0 + j] = layer.leaky ? std::max(v, 0.2f * v) : v;
    }
}

// The last `left` (< T + 1) columns in one block, with two partial sums when the block would have
// fewer than 8 chains.
template <class V, int H, int T>
__attribute__((always_inline)) inline void dense_tail(const Dense& layer, int padded, const float* x, int n,
                                                      int o0, int j0, int left, float* y) {
  if constexpr (T > 0) {
    if (left == T) return dense_block<V, H, T, (H * T < 8 ? 2 : 1)>(layer, padded, x, n, o0, j0, y);
    dense_tail<V, H, T - 1>(layer, padded, x, n, o0, j0, left, y);
  }
}

template <class V, int H, int C>
__attribute__((always_inline)) inline void dense_rows(const Dense& layer, int padded, const float* x, int n,
                                                      int o0, float* y) {
  int j0 = 0;
  for (; j0 + C <= n; j0 += C) dense_block<V, H, C, 1>(layer, padded, x, n, o0, j0, y);
  dense_tail<V, H, C - 1>(layer, padded, x, n, o0, j0, n - j0, y);
}

// Small n: SGEMM's packing of W costs more than the product itself. Each instruction set gets
// its own vector width, outputs per block (up to HMax vectors: weight_t is padded to 16 outputs)
// and column count, so accumulators and weights fit its registers (a 16-float vector on AVX2 was
// lowered piecewise, mostly to xmm: 655 us per batch-1 step, 5x the AVX2 kernel below;
// docs/PERFORMANCE.md). The last n % C columns go in one block, not one block per column (which
// read the weights once per column with two chains each).
template <class V, int HMax, int C>
__attribute__((always_inline)) inline void dense_small_with(const Dense& layer, const float* x, int n, float* y) {
  constexpr int W = sizeof(V) / sizeof(float);
  static_assert(kDenseBlock % W == 0 && HMax * W % kDenseBlock == 0, "blocks end on the padding");
  const int padded = (layer.out + kDenseBlock - 1) / kDenseBlock * kDenseBlock;
  for (int o0 = 0; o0 < layer.out;) {
    const int h = std::min(HMax, (padded - o0) / W);
    if constexpr (HMax >= 4) if (h == 4) dense_rows<V, 4, C>(layer, padded, x, n, o0, y);
    if constexpr (HMax >= 3) if (h == 3) dense_rows<V, 3, C>(layer, padded, x, n, o0, y);
    if constexpr (HMax >= 2) if (h == 2) dense_rows<V, 2, C>(layer, padded, x, n, o0, y);
    if (h == 1) dense_rows<V, 1, C>(layer, padded, x, n, o0, y);
    o0 += h * W;
  }
}
// Where the small kernel reads its inputs. Input i's value for column j is row(i)[offset(j)]:
// a matrix's rows are n apart; a k=3 convolution reads a copy of its signal with a zero before and
// after every row (PaddedSignal), where input 3c + k is channel c shifted by the tap k and column
// (sample b, position l) sits at b * (length + 2) + l * stride. No im2col pass: that copy of three
// times the signal, in rows of 3 to 33 floats, was a tenth of a batch-1 step.
struct MatrixInputs {
  const float* x;
  int n;
  static constexpr int kTaps = 1;
  const float* first() const { return x; }
  int channel_step() const { return n; }
  int offset(int j) const { return j; }
};
struct PaddedSignal {
  const float* x;  // (C, B, length + 2)
  int batch, length, stride, out_length;
  static constexpr int kTaps = 3;
  const float* first() const { return x; }
  int channel_step() const { return batch * (length + 2); }
  int offset(int j) const { return j / out_length * (length + 2) + j % out_length * stride; }
};

// One input's weights times its C columns into the sums.
template <int H, int C>
__attribute__((target("avx512f"), always_inline)) inline void small_step_avx512(__m512 (&acc)[C][H], const float* w,
                                                                                const float* xi, const int (&at)[C]) {
  __m512 wv[H];
  for (int h = 0; h < H; ++h) wv[h] = _mm512_load_ps(w + 16 * h);
  for (int j = 0; j < C; ++j) {
    const __m512 xb = _mm512_set1_ps(xi[at[j]]);
    for (int h = 0; h < H; ++h) acc[j][h] = _mm512_fmadd_ps(wv[h], xb, acc[j][h]);
  }
}

// The same on AVX-512 in intrinsics, with the weights on cache-line boundaries (aligned loads),
// the bias as the sums' start, and a column's outputs stored a vector at a time: one store where
// they are adjacent (n = 1), else a scatter. Taking each sum out of its register as a scalar
// was a third of a one-column product.
template <int H, int C, class Inputs>
__attribute__((target("avx512f"), always_inline)) inline void small_block_avx512(const Dense& layer, int padded,
                                                                                 const Inputs& in, int n, int o0,
                                                                                 int j0, float* y) {
  constexpr int K = H * C < 8 ? 2 : 1;
  __m512 acc[K][C][H];
  for (int h = 0; h < H; ++h) {
    const __m512 bias = _mm512_load_ps(layer.bias_t.data() + o0 + 16 * h);
    for (int j = 0; j < C; ++j) {
      acc[0][j][h] = bias;
      if constexpr (K == 2) acc[1][j][h] = _mm512_setzero_ps();
    }
  }
  int at[C];
  for (int j = 0; j < C; ++j) at[j] = in.offset(j0 + j);
  const auto [first, step] = weight_rows(layer, padded, o0, 0);
  const float* w = first;
  const float* xi = in.first();
  const int channel_step = in.channel_step();
  int tap = 0;
  auto next = [&]() __attribute__((always_inline)) {  // to input i + 1's row
    w += step;
    if (Inputs::kTaps == 1 || ++tap == Inputs::kTaps) {
      tap = 0;
      xi += channel_step - (Inputs::kTaps - 1);
    } else {
      ++xi;
    }
  };
  int i = 0;
  for (; i + K <= layer.in; i += K)
    for (int k = 0; k < K; ++k, next()) small_step_avx512<H, C>(acc[k], w, xi, at);
  for (; i < layer.in; ++i, next()) small_step_avx512<H, C>(acc[0], w, xi, at);
  const __m512i apart = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                           _mm512_set1_epi32(n));
  for (int h = 0; h < H; ++h) {
    const int o = o0 + 16 * h, left = layer.out - o;
    if (left <= 0) break;
    const __mmask16 m = lanes(0, left);
    for (int j = 0; j < C; ++j) {
      __m512 v = K == 2 ? _mm512_add_ps(acc[0][j][h], acc[K - 1][j][h]) : acc[0][j][h];
      if (layer.leaky) v = _mm512_max_ps(v, _mm512_mul_ps(_mm512_set1_ps(0.2f), v));
      float* out = y + static_cast<size_t>(o) * n + j0 + j;
      if (n == 1)
        _mm512_mask_storeu_ps(out, m, v);
      else
        _mm512_mask_i32scatter_ps(out, m, apart, v, 4);
    }
  }
}

template <int H, int C, class Inputs>
__attribute__((target("avx512f"), always_inline)) inline void small_tail_avx512(const Dense& layer, int padded,
                                                                                const Inputs& in, int n, int o0,
                                                                                int j0, int left, float* y) {
  if constexpr (C > 0) {
    if (left == C) return small_block_avx512<H, C>(layer, padded, in, n, o0, j0, y);
    small_tail_avx512<H, C - 1>(layer, padded, in, n, o0, j0, left, y);
  }
}

template <int H, class Inputs>
__attribute__((target("avx512f"), always_inline)) inline void small_rows_avx512(const Dense& layer, int padded,
                                                                                const Inputs& in, int n, int o0,
                                                                                float* y) {
  constexpr int C = 6;
  int j0 = 0;
  for (; j0 + C <= n; j0 += C) small_block_avx512<H, C>(layer, padded, in, n, o0, j0, y);
  small_tail_avx512<H, C - 1>(layer, padded, in, n, o0, j0, n - j0, y);
}

template <class Inputs>
__attribute__((target("avx512f"))) void small_avx512(const Dense& layer, const Inputs& in, int n, float* y) {
  const int padded = (layer.out + kDenseBlock - 1) / kDenseBlock * kDenseBlock;
  for (int o0 = 0; o0 < layer.out;) {
    const int h = std::min(4, (padded - o0) / 16);
    if (h == 4) small_rows_avx512<4>(layer, padded, in, n, o0, y);
    if (h == 3) small_rows_avx512<3>(layer, padded, in, n, o0, y);
    if (h == 2) small_rows_avx512<2>(layer, padded, in, n, o0, y);
    if (h == 1) small_rows_avx512<1>(layer, padded, in, n, o0, y);
    o0 += h * 16;
  }
}
void dense_small_avx512(const Dense& layer, const float* x, int n, float* y) {
  small_avx512(layer, MatrixInputs{x, n}, n, y);
}
__attribute__((target("avx2,fma"))) void dense_small_avx2(const Dense& l, const float* x, int n, float* y) {
  dense_small_with<V8, 2, 6>(l, x, n, y);
}
void dense_small_sse(const Dense& l, const float* x, int n, float* y) { dense_small_with<V4, 4, 2>(l, x, n, y); }

using DenseKernel = void (*)(const Dense&, const float*, int, float*);
DenseKernel pick_dense_small() {
  if (kAvx512) return dense_small_avx512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return dense_small_avx2;
  return dense_small_sse;
}
const DenseKernel dense_small = pick_dense_small();

// Large n on AVX-512. OpenBLAS 0.3.21 takes this CPU (AMD Zen 5) for a Haswell and runs AVX2
// kernels at half the core's peak. Columns go in panels of 48: a panel's rows of x, up to
// kPanelDepth inputs at a time, are copied into one contiguous block (x's rows are B*L floats
// apart, a stride that maps them onto a few cache sets), and every block of 8 outputs passes over
// it with 8 x 3 accumulators, the 8 weights of an input broadcast from weight_t.
constexpr int kPanel = 48, kPanelDepth = 128;

__attribute__((target("avx512f"))) void dense_panel_avx512(const Dense& layer, int padded, const float* panel,
                                                           int k0, int depth, int n, int j0, int cols, float* y) {
  const int vectors = (cols + 15) / 16;
  auto mask = [&](int v) { return lanes(0, cols - 16 * v); };
  for (int o0 = 0; o0 < layer.out; o0 += 8) {
    const int rows = std::min(8, layer.out - o0);
    __m512 acc[8][3];
    for (int r = 0; r < 8; ++r)
      for (int v = 0; v < 3; ++v)
        acc[r][v] = r >= rows ? _mm512_setzero_ps()
                    : k0 == 0 ? _mm512_set1_ps(layer.bias[o0 + r])
                              : _mm512_maskz_loadu_ps(mask(v), y + static_cast<size_t>(o0 + r) * n + j0 + 16 * v);
    const auto [first, step] = weight_rows(layer, padded, o0, k0);
    const float* w = first;
    const float* xi = panel;
    for (int i = 0; i < depth; ++i, w += step, xi += kPanel) {
      const __m512 x0 = _mm512_loadu_ps(xi), x1 = _mm512_loadu_ps(xi + 16), x2 = _mm512_loadu_ps(xi + 32);
      for (int r = 0; r < 8; ++r) {
        const __m512 wr = _mm512_set1_ps(w[r]);
        acc[r][0] = _mm512_fmadd_ps(wr, x0, acc[r][0]);
        acc[r][1] = _mm512_fmadd_ps(wr, x1, acc[r][1]);
        acc[r][2] = _mm512_fmadd_ps(wr, x2, acc[r][2]);
      }
    }
    if (layer.leaky && k0 + depth == layer.in)
      for (int r = 0; r < rows; ++r)
        for (int v = 0; v < 3; ++v) acc[r][v] = _mm512_max_ps(acc[r][v], _mm512_mul_ps(_mm512_set1_ps(0.2f), acc[r][v]));
    for (int r = 0; r < rows; ++r)
      for (int v = 0; v < vectors; ++v)
        _mm512_mask_storeu_ps(y + static_cast<size_t>(o0 + r) * n + j0 + 16 * v, mask(v), acc[r][v]);
  }
}

// Fills a panel with rows k0 .. k0+depth-1 of a matrix's columns j0 .. j0+cols-1, zero beyond cols:
// three vectors a row (std::copy_n was a memmove call per row of 48 floats, 2% of a server frame).
struct MatrixRows {
  const float* x;
  int n;
  void begin(int, int) {}
  __attribute__((target("avx512f"))) void fill(float* panel, int k0, int depth, int j0, int cols) const {
    const __mmask16 masks[3] = {lanes(0, cols), lanes(0, cols - 16), lanes(0, cols - 32)};
    for (int i = 0; i < depth; ++i) {
      const float* from = x + static_cast<size_t>(k0 + i) * n + j0;
      float* to = panel + i * kPanel;
      for (int v = 0; v < 3; ++v) _mm512_storeu_ps(to + 16 * v, _mm512_maskz_loadu_ps(masks[v], from + 16 * v));
    }
  }
};

// The same rows of im2col3's columns, read from the signal itself. Stride 1: row 3c + k is
// channel c shifted by k - 1 with zeros at each sample's ends; a vector of 16 columns is one masked
// load where the columns run on through the samples (all positions computed), two where the
// positions computed stop short of the signal's (the decoder's last block) and the vector spans
// two samples. Stride 2 onto half the length: the even lanes of two loads (gathers cost more than
// the products of the encoder's narrow layers). Otherwise masked gathers through offsets computed
// once per panel.
struct ConvRows {
  const float* x;
  int batch, length, stride, out_length;
  bool loads = false;            // stride 1 and at most two samples a vector: loads, not gathers
  bool pairs = false;            // stride 2 onto half the length: column j reads 2j + k - 1
  __mmask16 masks[3][3][2] = {};  // [tap][vector][segment]: lanes inside the sample and the panel
  int shifts[3][2] = {};          // [vector][segment]: a lane's column to its position in a channel's row
  int offsets[3][kPanel] = {};    // gathers: [tap][column] within a channel's row (under the masks)

  __attribute__((target("avx512f"))) void begin(int j0, int cols) {
    loads = stride == 1 && (out_length == length || out_length >= 16);
    pairs = stride == 2 && length == 2 * out_length;
    for (auto& tap : masks)
      for (auto& vector : tap) vector[0] = vector[1] = 0;
    // Column j0 + t is position l of sample b, stepped along (a division per column was 10% of a
    // batch-256 step).
    int first_sample[3] = {-1, -1, -1};
    for (int t = 0, b = j0 / out_length, l = j0 % out_length; t < kPanel; ++t) {
      const int v = t / 16;
      if (first_sample[v] < 0) first_sample[v] = b;
      // With every position computed the samples run on, so one segment covers the vector.
      const int segment = out_length == length ? 0 : b - first_sample[v];
      if (loads) shifts[v][segment] = b * length + l - t;
      for (int k = 0; k < 3; ++k) {
        const int from = l * stride + k - 1;
        const bool inside = t < cols && from >= 0 && from < length;
        if (!loads && !pairs) offsets[k][t] = inside ? b * length + from : 0;
        __mmask16& mask = masks[k][v][loads ? segment : 0];  // loads: at most two samples a vector
        if (inside) mask = static_cast<__mmask16>(mask | (1u << (t % 16)));
      }
      if (++l == out_length) l = 0, ++b;
    }
  }
  __attribute__((target("avx512f"))) void fill(float* panel, int k0, int depth, int j0, int) const {
    const size_t row = static_cast<size_t>(batch) * length;
    const __m512i evens = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    for (int i = 0; i < depth; ++i) {
      const int c = (k0 + i) / 3, k = (k0 + i) % 3;
      const float* xc = x + c * row;
      float* to = panel + i * kPanel;
      for (int v = 0; v < 3; ++v) {
        __m512 r;
        if (loads) {
          // Lane t reads xc[t + shift + k - 1]; masked lanes are not read, so the ends are safe.
          r = _mm512_maskz_loadu_ps(masks[k][v][0], xc + 16 * v + shifts[v][0] + k - 1);
          if (masks[k][v][1]) r = _mm512_mask_loadu_ps(r, masks[k][v][1], xc + 16 * v + shifts[v][1] + k - 1);
        } else if (pairs) {
          // Positions 2j + k - 1 of 16 columns: the even lanes of 32 loaded values (masked to the
          // channel's row), then zero where a sample's end is crossed.
          const int from = 2 * (j0 + 16 * v) + k - 1, end = static_cast<int>(row);
          const __m512 low = _mm512_maskz_loadu_ps(lanes(-from, end - from), xc + from);
          const __m512 high = _mm512_maskz_loadu_ps(lanes(-from - 16, end - from - 16), xc + from + 16);
          r = _mm512_maskz_mov_ps(masks[k][v][0], _mm512_permutex2var_ps(low, evens, high));
        } else {
          const __m512i at = _mm512_loadu_si512(offsets[k] + 16 * v);
          r = _mm512_mask_i32gather_ps(_mm512_setzero_ps(), masks[k][v][0], at, xc, 4);
        }
        _mm512_storeu_ps(to + 16 * v, r);
      }
    }
  }
};

template <class Rows>
__attribute__((target("avx512f"))) void dense_large_avx512(const Dense& layer, Rows rows, int n, float* y) {
  alignas(64) thread_local float panel[kPanelDepth * kPanel];  // static storage: nothing allocated per call
  const int padded = (layer.out + kDenseBlock - 1) / kDenseBlock * kDenseBlock;
  for (int j0 = 0; j0 < n; j0 += kPanel) {
    const int cols = std::min(kPanel, n - j0);
    rows.begin(j0, cols);
    for (int k0 = 0; k0 < layer.in; k0 += kPanelDepth) {
      const int depth = std::min(kPanelDepth, layer.in - k0);
      rows.fill(panel, k0, depth, j0, cols);
      dense_panel_avx512(layer, padded, panel, k0, depth, n, j0, cols, y);
    }
  }
}

// Elsewhere SGEMM, bias first.
void dense_large_blas(const Dense& layer, const float* x, int n, float* y) {
  for (int o = 0; o < layer.out; ++o) std::fill(y + static_cast<size_t>(o) * n, y + static_cast<size_t>(o + 1) * n, layer.bias[o]);
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, layer.out, n, layer.in, 1.0f,
              layer.weight.data(), layer.in, x, n, 1.0f, y, n);
  if (layer.leaky) leaky_relu(y, layer.out * n);
}

}  // namespace

void dense(const Dense& layer, const float* x, int n, float* y) {
  if (n < kSmallDenseColumns) return dense_small(layer, x, n, y);
  if (kAvx512) return dense_large_avx512(layer, MatrixRows{x, n}, n, y);
  dense_large_blas(layer, x, n, y);
}

void conv3(const Dense& layer, const float* x, int batch, int length, int stride, int out_length,
           float* col, float* y) {
  const int n = batch * out_length;
  if (n >= kSmallDenseColumns && kAvx512)
    return dense_large_avx512(layer, ConvRows{x, batch, length, stride, out_length}, n, y);
  if (kAvx512) {
    const size_t rows = static_cast<size_t>(layer.in / 3) * batch;
    for (size_t r = 0; r < rows; ++r) {
      float* to = col + r * (length + 2);
      to[0] = to[length + 1] = 0.0f;
      std::copy_n(x + r * length, length, to + 1);
    }
    return small_avx512(layer, PaddedSignal{col, batch, length, stride, out_length}, n, y);
  }
  im2col3(x, layer.in / 3, batch, length, stride, out_length, col);
  dense(layer, col, n, y);
}

// Rows are short (3 to 33 positions): a call to memmove per row costs more than the copy, so
// GCC may not turn the loops into one.
__attribute__((optimize("no-tree-loop-distribute-patterns")))
void im2col3(const float* x, int channels, int batch, int length, int stride, int out_length,
             float* col) {
  const size_t n = static_cast<size_t>(batch) * out_length;
  for (int k = 0; k < 3; ++k) {
    // Output positions [lo, hi) read input position l * stride + k - 1 inside the signal.
    const int lo = k == 0 ? 1 : 0;
    const int hi = length - k < 0 ? 0 : std::min(out_length, (length - k) / stride + 1);
    for (int c = 0; c < channels; ++c) {
      float* row = col + (static_cast<size_t>(c) * 3 + k) * n;
      for (int b = 0; b < batch; ++b) {
        const float* in = x + (static_cast<size_t>(c) * batch + b) * length + (k - 1);
        float* out = row + static_cast<size_t>(b) * out_length;
        for (int l = 0; l < lo; ++l) out[l] = 0.0f;
        for (int l = lo; l < hi; ++l) out[l] = in[l * stride];
        for (int l = std::max(hi, lo); l < out_length; ++l) out[l] = 0.0f;
      }
    }
  }
}

namespace {

// Rows of 16 positions or more (17 and 33 in the shipped decoder, most of the outputs) 16
// positions at a time: the even and odd outputs as two vectors, interleaved by permutations.
// Shorter rows stay scalar: masked loads and stores cost more than they save there.
__attribute__((target("avx512f"))) void transpose_conv3_avx512(const float* t, int out, int batch, int length,
                                                               const float* bias, float* y) {
  const int out_length = 2 * length - 1;
  const size_t n = static_cast<size_t>(batch) * length;
  const __m512i low = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
  const __m512i high = _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
  const __m512 slope = _mm512_set1_ps(0.2f);
  for (int o = 0; o < out; ++o) {
    const float* t0 = t + static_cast<size_t>(o) * n;
    const float* t1 = t + static_cast<size_t>(out + o) * n;
    const float* t2 = t + static_cast<size_t>(2 * out + o) * n;
    const __m512 b = _mm512_set1_ps(bias[o]);
    for (int s = 0; s < batch; ++s) {
      float* row = y + (static_cast<size_t>(o) * batch + s) * out_length;
      const size_t at = static_cast<size_t>(s) * length;
      for (int m0 = 0; m0 < length; m0 += 16) {
        const __mmask16 even = lanes(0, length - m0), odd = lanes(0, length - 1 - m0);
        __m512 e = _mm512_add_ps(_mm512_maskz_loadu_ps(even, t1 + at + m0), b);
        __m512 d = _mm512_add_ps(_mm512_add_ps(_mm512_maskz_loadu_ps(odd, t0 + at + m0 + 1),
                                               _mm512_maskz_loadu_ps(odd, t2 + at + m0)), b);
        e = _mm512_max_ps(e, _mm512_mul_ps(slope, e));
        d = _mm512_max_ps(d, _mm512_mul_ps(slope, d));
        const int left = out_length - 2 * m0;  // outputs from 2 * m0 on
        _mm512_mask_storeu_ps(row + 2 * m0, lanes(0, left), _mm512_permutex2var_ps(e, low, d));
        _mm512_mask_storeu_ps(row + 2 * m0 + 16, lanes(0, left - 16), _mm512_permutex2var_ps(e, high, d));
      }
    }
  }
}

}  // namespace

void transpose_conv3_gather_leaky(const float* t, int out, int batch, int length, const float* bias,
                            float* y) {
  if (kAvx512 && length >= 16) return transpose_conv3_avx512(t, out, batch, length, bias, y);
  // Output position j = 2l - 1 + k: even j = 2m reads tap 1 at m, odd j = 2m+1 taps 0 at m+1
  // and 2 at m.
  const int out_length = 2 * length - 1;
  const size_t n = static_cast<size_t>(batch) * length;
  for (int o = 0; o < out; ++o) {
    const float* t0 = t + static_cast<size_t>(o) * n;
    const float* t1 = t + static_cast<size_t>(out + o) * n;
    const float* t2 = t + static_cast<size_t>(2 * out + o) * n;
    for (int b = 0; b < batch; ++b) {
      float* row = y + (static_cast<size_t>(o) * batch + b) * out_length;
      const size_t s = static_cast<size_t>(b) * length;
      for (int m = 0; m < length; ++m) {
        const float v = t1[s + m] + bias[o];
        row[2 * m] = std::max(v, 0.2f * v);
      }
      for (int m = 0; m + 1 < length; ++m) {
        const float v = t0[s + m + 1] + t2[s + m] + bias[o];
        row[2 * m + 1] = std::max(v, 0.2f * v);
      }
    }
  }
}

void leaky_relu(float* x, int n) {
  for (int i = 0; i < n; ++i) x[i] = std::max(x[i], 0.2f * x[i]);  // branch-free: vectorises
}

namespace {

// exp(x) for x in [0, 88] (Cephes' expf: 2^k times a polynomial of the remainder).
__attribute__((target("avx512f"), always_inline)) inline __m512 exp512(__m512 x) {
  const __m512 k = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  x = _mm512_fnmadd_ps(k, _mm512_set1_ps(0.693359375f), x);
  x = _mm512_fnmadd_ps(k, _mm512_set1_ps(-2.12194440e-4f), x);
  __m512 p = _mm512_set1_ps(1.9875691500e-4f);
  for (float c : {1.3981999507e-3f, 8.3334519073e-3f, 4.1665795894e-2f, 1.6666665459e-1f, 5.0000001201e-1f})
    p = _mm512_fmadd_ps(p, x, _mm512_set1_ps(c));
  p = _mm512_fmadd_ps(p, _mm512_mul_ps(x, x), _mm512_add_ps(x, _mm512_set1_ps(1.0f)));
  return _mm512_scalef_ps(p, k);
}

__attribute__((target("avx512f"))) void soft_bound_avx512(float* x, int n, float bound) {
  const __m512 inv = _mm512_set1_ps(1.0f / bound), scale = _mm512_set1_ps(bound);
  for (int i = 0; i < n; i += 16) {
    const __mmask16 m = lanes(0, n - i);
    const __m512 t = _mm512_mul_ps(_mm512_maskz_loadu_ps(m, x + i), inv);
    const __m512 a = _mm512_abs_ps(t);
    // |t| < 0.625: t + t^3 P(t^2).
    const __m512 z = _mm512_mul_ps(t, t);
    __m512 p = _mm512_set1_ps(-5.70498872745e-3f);
    for (float c : {2.06390887954e-2f, -5.37397155531e-2f, 1.33314422036e-1f, -3.33332819422e-1f})
      p = _mm512_fmadd_ps(p, z, _mm512_set1_ps(c));
    const __m512 small = _mm512_fmadd_ps(_mm512_mul_ps(p, z), t, t);
    // Above: 1 - 2 / (exp(2|t|) + 1) with t's sign (|t| capped where the result is 1 anyway).
    const __m512 e = exp512(_mm512_min_ps(_mm512_add_ps(a, a), _mm512_set1_ps(88.0f)));
    const __m512 large = _mm512_sub_ps(_mm512_set1_ps(1.0f),
                                       _mm512_div_ps(_mm512_set1_ps(2.0f), _mm512_add_ps(e, _mm512_set1_ps(1.0f))));
    const __mmask16 negative = _mm512_cmp_ps_mask(t, _mm512_setzero_ps(), _CMP_LT_OQ);
    const __m512 signed_large = _mm512_mask_sub_ps(large, negative, _mm512_setzero_ps(), large);
    const __mmask16 below = _mm512_cmp_ps_mask(a, _mm512_set1_ps(0.625f), _CMP_LT_OQ);
    _mm512_mask_storeu_ps(x + i, m, _mm512_mul_ps(scale, _mm512_mask_blend_ps(below, signed_large, small)));
  }
}

}  // namespace

void soft_bound(float* x, int n, float bound) {
  if (kAvx512) return soft_bound_avx512(x, n, bound);
  for (int i = 0; i < n; ++i) x[i] = bound * std::tanh(x[i] / bound);
}

void add_leaky(float* x, const float* residual, int n) {
  for (int i = 0; i < n; ++i) {
    const float v = x[i] + residual[i];
    x[i] = std::max(v, 0.2f * v);
  }
}

// Every pass runs along the (C, B*L) rows, which vectorises: the channels' sums per column first,
// then each sample's few columns added up (one sample at a time over C rows of a few positions
// was a chain of scalar additions per sample).
__attribute__((target_clones("avx512f", "default")))
void layer_norm_leaky(float* x, int channels, int batch, int length, const float* gamma,
                const float* beta, float* scratch) {
  const size_t n = static_cast<size_t>(batch) * length;
  const double count = static_cast<double>(channels) * length;
  float* mean = scratch;       // per column: the channels' sum, then its sample's mean
  float* inv = scratch + n;    // per column: the squared deviations' sum, then 1 / sd
  // Per sample, the columns' sums become the value of every column.
  auto per_sample = [&](float* column, auto&& f) {
    for (int b = 0; b < batch; ++b) {
      float* c = column + static_cast<size_t>(b) * length;
      double sum = 0;
      for (int l = 0; l < length; ++l) sum += c[l];
      std::fill_n(c, length, static_cast<float>(f(sum)));
    }
  };
  std::fill_n(mean, n, 0.0f);
  for (int c = 0; c < channels; ++c)
    for (size_t j = 0; j < n; ++j) mean[j] += x[c * n + j];
  per_sample(mean, [&](double sum) { return sum / count; });
  std::fill_n(inv, n, 0.0f);
  for (int c = 0; c < channels; ++c)
    for (size_t j = 0; j < n; ++j) {
      const float d = x[c * n + j] - mean[j];
      inv[j] += d * d;
    }
  per_sample(inv, [&](double sum) { return 1.0 / std::sqrt(sum / count + 1e-5); });
  for (int c = 0; c < channels; ++c)
    for (size_t j = 0; j < n; ++j) {
      const float v = (x[c * n + j] - mean[j]) * inv[j] * gamma[c] + beta[c];
      x[c * n + j] = std::max(v, 0.2f * v);
    }
}

namespace {

// Rows r0 .. r0+R-1 of adaptive_norm side by side: each row's sums run in its own order, as one
// row alone would, while the R chains of additions hide each other's latency.
template <int R>
inline void adaptive_norm_rows(float* h, size_t r0, int batch, int length, const float* gamma,
                               const float* beta, const float* mu_hat, const float* sigma_hat) {
  float* v[R];
  float sum[R] = {}, sq[R] = {}, mean[R];
  for (int k = 0; k < R; ++k) v[k] = h + (r0 + k) * length;
  for (int l = 0; l < length; ++l)
    for (int k = 0; k < R; ++k) sum[k] += v[k][l];
  for (int k = 0; k < R; ++k) mean[k] = sum[k] / static_cast<float>(length);
  for (int l = 0; l < length; ++l)
    for (int k = 0; k < R; ++k) sq[k] += (v[k][l] - mean[k]) * (v[k][l] - mean[k]);
  for (int k = 0; k < R; ++k) {
    const size_t r = r0 + k;
    const int c = static_cast<int>(r / batch);
    const float sd = std::sqrt(std::max(sq[k] / static_cast<float>(length), 1e-12f));
    const float scale = gamma[c] / (sd + 1e-5f);
    const float g = sigma_hat ? sigma_hat[r] : 1.0f;
    const float m = mu_hat ? mu_hat[r] : 0.0f;
    for (int l = 0; l < length; ++l) v[k][l] = g * ((v[k][l] - mean[k]) * scale + beta[c]) + m;
  }
}

// AVX-512 for rows of 16 positions or more (the rows of 17, 33 and 65 hold most of the values,
// which the scalar chains above took one at a time): full vectors, then the row's last positions
// one by one. No access crosses into the next row: a masked store that spans it stalls the next
// row's loads until the store retires (measured 2x slower than the scalar rows). Rows go in blocks
// of 16, each pass over all 16 before the next: one row's sum, mean, squares, deviation and scale
// are a chain of dependent reductions that a row at a time left the core waiting on.
__attribute__((target("avx512f"))) void adaptive_norm_avx512(float* h, int channels, int batch, int length,
                                                             const float* gamma, const float* beta,
                                                             const float* mu_hat, const float* sigma_hat) {
  const int full = length / 16 * 16;
  const float count = static_cast<float>(length);
  const size_t rows = static_cast<size_t>(channels) * batch;
  alignas(64) float mean[16], scale[16];
  for (size_t r0 = 0; r0 < rows; r0 += 16) {
    const int block = static_cast<int>(std::min<size_t>(16, rows - r0));
    for (int k = 0; k < block; ++k) {
      const float* v = h + (r0 + k) * length;
      __m512 sum = _mm512_setzero_ps();
      for (int l = 0; l < full; l += 16) sum = _mm512_add_ps(sum, _mm512_loadu_ps(v + l));
      float total = _mm512_reduce_add_ps(sum);
      for (int l = full; l < length; ++l) total += v[l];
      mean[k] = total / count;
    }
    for (int k = 0; k < block; ++k) {
      const float* v = h + (r0 + k) * length;
      const __m512 mv = _mm512_set1_ps(mean[k]);
      __m512 sq = _mm512_setzero_ps();
      for (int l = 0; l < full; l += 16) {
        const __m512 d = _mm512_sub_ps(_mm512_loadu_ps(v + l), mv);
        sq = _mm512_fmadd_ps(d, d, sq);
      }
      float squares = _mm512_reduce_add_ps(sq);
      for (int l = full; l < length; ++l) squares += (v[l] - mean[k]) * (v[l] - mean[k]);
      const float sd = std::sqrt(std::max(squares / count, 1e-12f));
      scale[k] = gamma[(r0 + k) / batch] / (sd + 1e-5f);
    }
    for (int k = 0; k < block; ++k) {
      const size_t r = r0 + k;
      float* v = h + r * length;
      const float b = beta[r / batch], g = sigma_hat ? sigma_hat[r] : 1.0f, m = mu_hat ? mu_hat[r] : 0.0f;
      const __m512 mv = _mm512_set1_ps(mean[k]), sv = _mm512_set1_ps(scale[k]), bv = _mm512_set1_ps(b),
                   gv = _mm512_set1_ps(g), m_v = _mm512_set1_ps(m);
      for (int l = 0; l < full; l += 16)
        _mm512_storeu_ps(v + l, _mm512_fmadd_ps(gv, _mm512_fmadd_ps(_mm512_sub_ps(_mm512_loadu_ps(v + l), mv), sv, bv), m_v));
      for (int l = full; l < length; ++l) v[l] = g * ((v[l] - mean[k]) * scale[k] + b) + m;
    }
  }
}

// Rows shorter than 16 positions (3, 5 and 9 in the shipped decoder), 16 rows at a time with a
// row per lane: the rows are adjacent, so position l of 16 rows is a gather at stride `length`,
// which gives each row's sums in its own lane. The output then runs along the memory, each vector
// of 16 positions taking its rows' terms through a permutation (scattering it back to the rows
// cost more; so did gathering the longer rows, twice per row: 2.2x slower than a row at a time).
// Returns the rows done (whole blocks of 16).
__attribute__((target("avx512f"))) size_t adaptive_norm_lanes_avx512(float* h, size_t rows, int batch, int length,
                                                                     const float* gamma, const float* beta,
                                                                     const float* mu_hat, const float* sigma_hat) {
  const __m512i at = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                        _mm512_set1_epi32(length));
  const __m512 count = _mm512_set1_ps(static_cast<float>(length));
  __m512 x[15];
  alignas(64) float g[16], b[16];
  int row_of[16 * 15];  // the row (lane) of each of a block's 16 * length values
  for (int i = 0; i < 16 * length; ++i) row_of[i] = i / length;
  size_t r0 = 0;
  for (; r0 + 16 <= rows; r0 += 16) {
    float* v = h + r0 * length;
    __m512 sum = _mm512_setzero_ps();
    for (int l = 0; l < length; ++l) {
      x[l] = _mm512_i32gather_ps(at, v + l, 4);
      sum = _mm512_add_ps(sum, x[l]);
    }
    const __m512 mean = _mm512_div_ps(sum, count);
    __m512 sq = _mm512_setzero_ps();
    for (int l = 0; l < length; ++l) {
      const __m512 d = _mm512_sub_ps(x[l], mean);
      sq = _mm512_fmadd_ps(d, d, sq);
    }
    const __m512 sd = _mm512_sqrt_ps(_mm512_max_ps(_mm512_div_ps(sq, count), _mm512_set1_ps(1e-12f)));
    for (int t = 0; t < 16; ++t) {  // row r = c * batch + sample
      const size_t c = (r0 + t) / batch;
      g[t] = gamma[c];
      b[t] = beta[c];
    }
    const __m512 scale = _mm512_div_ps(_mm512_load_ps(g), _mm512_add_ps(sd, _mm512_set1_ps(1e-5f)));
    const __m512 style_g = sigma_hat ? _mm512_loadu_ps(sigma_hat + r0) : _mm512_set1_ps(1.0f);
    const __m512 style_m = mu_hat ? _mm512_loadu_ps(mu_hat + r0) : _mm512_setzero_ps();
    // out = (h - mean) * a + off per row
    const __m512 a = _mm512_mul_ps(style_g, scale), off = _mm512_fmadd_ps(style_g, _mm512_load_ps(b), style_m);
    for (int k = 0; k < length; ++k) {
      const __m512i row = _mm512_loadu_si512(row_of + 16 * k);
      const __m512 centred = _mm512_sub_ps(_mm512_loadu_ps(v + 16 * k), _mm512_permutexvar_ps(row, mean));
      _mm512_storeu_ps(v + 16 * k, _mm512_fmadd_ps(centred, _mm512_permutexvar_ps(row, a), _mm512_permutexvar_ps(row, off)));
    }
  }
  return r0;
}

}  // namespace

void adaptive_norm(float* h, int channels, int batch, int length, const float* gamma,
                   const float* beta, const float* mu_hat, const float* sigma_hat) {
  if (kAvx512 && length >= 16) return adaptive_norm_avx512(h, channels, batch, length, gamma, beta, mu_hat, sigma_hat);
  // Row r = c * batch + b holds channel c of sample b; mu_hat and sigma_hat are indexed alike.
  const size_t rows = static_cast<size_t>(channels) * batch;
  size_t r = kAvx512 ? adaptive_norm_lanes_avx512(h, rows, batch, length, gamma, beta, mu_hat, sigma_hat) : 0;
  for (; r + 4 <= rows; r += 4) adaptive_norm_rows<4>(h, r, batch, length, gamma, beta, mu_hat, sigma_hat);
  for (; r < rows; ++r) adaptive_norm_rows<1>(h, r, batch, length, gamma, beta, mu_hat, sigma_hat);
}

static float sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

void gru_update(const float* gi, const float* gh, int hidden, int batch, float* h) {
  const size_t n = static_cast<size_t>(hidden) * batch;
  for (size_t i = 0; i < n; ++i) {
    const float r = sigmoid(gi[i] + gh[i]);
    const float z = sigmoid(gi[n + i] + gh[n + i]);
    const float c = std::tanh(gi[2 * n + i] + r * gh[2 * n + i]);
    h[i] = (1 - z) * c + z * h[i];
  }
}

void lstm_update(const float* gi, const float* gh, int hidden, int batch, float* h, float* c) {
  const size_t n = static_cast<size_t>(hidden) * batch;
  for (size_t i = 0; i < n; ++i) {
    const float in = sigmoid(gi[i] + gh[i]);
    const float forget = sigmoid(gi[n + i] + gh[n + i]);
    const float cell = std::tanh(gi[2 * n + i] + gh[2 * n + i]);
    const float out = sigmoid(gi[3 * n + i] + gh[3 * n + i]);
    c[i] = forget * c[i] + in * cell;
    h[i] = out * std::tanh(c[i]);
  }
}

}  // namespace motion
