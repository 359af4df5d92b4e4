#include "model/generate/pose_search.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace motion {
namespace {

// Padding slots sit this far out in every dimension: never nearest, and their distance stays
// finite for any rank the filters accept (256 x 1e34 < FLT_MAX).
constexpr float kFar = 1e17f;

// Orders frames[begin, end) into blocks of kBlock: split at a whole number of blocks near the
// median along the dimension of widest spread, recursively.
void order_blocks(const std::vector<float>& keys, size_t K, std::vector<uint32_t>& frames,
                  size_t begin, size_t end) {
  const size_t n = end - begin, blocks = (n + PoseSearch::kBlock - 1) / PoseSearch::kBlock;
  if (blocks <= 1) return;
  size_t widest = 0;
  float spread = -1;
  for (size_t k = 0; k < K; ++k) {
    float lo = INFINITY, hi = -INFINITY;
    for (size_t i = begin; i < end; ++i) {
      lo = std::min(lo, keys[frames[i] * K + k]);
      hi = std::max(hi, keys[frames[i] * K + k]);
    }
    if (hi - lo > spread) spread = hi - lo, widest = k;
  }
  const size_t middle = begin + blocks / 2 * PoseSearch::kBlock;
  std::nth_element(frames.begin() + begin, frames.begin() + middle, frames.begin() + end,
                   [&](uint32_t a, uint32_t b) { return keys[a * K + widest] < keys[b * K + widest]; });
  order_blocks(keys, K, frames, begin, middle);
  order_blocks(keys, K, frames, middle, end);
}

typedef float V8 __attribute__((vector_size(32), aligned(4)));
typedef float V4 __attribute__((vector_size(16), aligned(4)));
typedef int M8 __attribute__((vector_size(32)));
typedef int M4 __attribute__((vector_size(16)));

// The first kPruneRank dimensions (the PCA basis's largest) are summed first; a block whose
// partial sums all exceed the best distance is left there.
constexpr size_t kPruneRank = 8;

// Adds dimensions [from, to) of one block's frames to its sums.
template <class V>
__attribute__((always_inline)) inline void add_dimensions(V* acc, const float* block, const float* q,
                                                          size_t from, size_t to) {
  constexpr size_t W = sizeof(V) / sizeof(float), U = PoseSearch::kBlock / W;
  for (size_t k = from; k < to; ++k)
    for (size_t u = 0; u < U; ++u) {
      V c;
      __builtin_memcpy(&c, block + k * PoseSearch::kBlock + u * W, sizeof(V));
      const V e = c - q[k];
      acc[u] += e * e;
    }
}

struct Best {
  float distance = INFINITY;
  uint32_t frame = UINT32_MAX;
};

// Every frame's distance sums its dimensions in order with the same operations as a plain loop
// (no contraction into fused multiply-adds in this file), so equal frames tie exactly.
template <class V, class M>
__attribute__((always_inline)) inline void visit(const float* block, const uint32_t* frames, size_t K,
                                                 const float* q, Best& best) {
  constexpr size_t W = sizeof(V) / sizeof(float), U = PoseSearch::kBlock / W;
  V acc[U] = {};
  const size_t P = std::min(K, kPruneRank);
  add_dimensions<V>(acc, block, q, 0, P);
  M within = {};
  for (size_t u = 0; u < U; ++u) within |= acc[u] <= best.distance;
  int lanes[W];
  __builtin_memcpy(lanes, &within, sizeof lanes);
  bool any = false;
  for (int l : lanes) any |= l != 0;
  if (!any) return;
  add_dimensions<V>(acc, block, q, P, K);
  float d[PoseSearch::kBlock];
  __builtin_memcpy(d, acc, sizeof d);
  for (size_t i = 0; i < PoseSearch::kBlock; ++i)
    if (d[i] < best.distance || (d[i] == best.distance && frames[i] < best.frame))
      best = {d[i], frames[i]};
}

// Each block's box distance from q into bound (boxes dimension-major, K x `blocks`, a multiple of
// the vector width). It is a lower bound of every frame's distance in the block, in floats too:
// each term's difference and square round monotonically, and so does the sum in the same order.
template <class V>
__attribute__((always_inline)) inline void box_distances(const float* low, const float* high, size_t blocks,
                                                         size_t K, const float* q, float* bound) {
  constexpr size_t W = sizeof(V) / sizeof(float);
  for (size_t b = 0; b < blocks; b += W) {
    V sum = {};
    for (size_t k = 0; k < K; ++k) {
      V lo, hi;
      __builtin_memcpy(&lo, low + k * blocks + b, sizeof(V));
      __builtin_memcpy(&hi, high + k * blocks + b, sizeof(V));
      V g = lo - q[k];
      const V above = q[k] - hi;
      g = g > above ? g : above;
      g = g > 0 ? g : 0;
      sum += g * g;
    }
    __builtin_memcpy(bound + b, &sum, sizeof(V));
  }
}

// out (rows values) = basis (input-major, I x rows) applied to key (I): four vectors of outputs
// at a time, each summing its inputs in order (so equal to a plain loop per output).
template <class V>
__attribute__((always_inline)) inline void project(const float* basis, size_t I, size_t rows,
                                                   const float* key, float* out) {
  constexpr size_t W = sizeof(V) / sizeof(float);
  for (size_t r = 0; r < rows; r += 4 * W) {
    V acc[4] = {};
    for (size_t i = 0; i < I; ++i) {
      const float* b = basis + i * rows + r;
      for (size_t u = 0; u < 4; ++u) {
        V x;
        __builtin_memcpy(&x, b + u * W, sizeof(V));
        acc[u] += x * key[i];
      }
    }
    __builtin_memcpy(out + r, acc, sizeof acc);
  }
}

// What a search reads, as the PoseSearch holds it.
struct Layout {
  const float* basis;
  size_t I, rows, K;
  const float* keys;
  const uint32_t* frames;
  const float *low, *high;
  size_t blocks, box_blocks;
};

template <class V, class M>
__attribute__((always_inline)) inline size_t search(const Layout& s, const float* key) {
  thread_local std::vector<float> q, bound;
  q.resize(s.rows);
  bound.resize(s.box_blocks);
  project<V>(s.basis, s.I, s.rows, key, q.data());
  box_distances<V>(s.low, s.high, s.box_blocks, s.K, q.data(), bound.data());
  const size_t first = std::min_element(bound.begin(), bound.begin() + s.blocks) - bound.begin();
  Best best;
  const size_t stride = s.K * PoseSearch::kBlock;
  visit<V, M>(s.keys + first * stride, s.frames + first * PoseSearch::kBlock, s.K, q.data(), best);
  for (size_t b = 0; b < s.blocks; ++b)
    if (b != first && bound[b] <= best.distance)
      visit<V, M>(s.keys + b * stride, s.frames + b * PoseSearch::kBlock, s.K, q.data(), best);
  return best.frame;
}

using SearchFn = size_t (*)(const Layout&, const float*);
__attribute__((target("avx2"))) size_t search_avx2(const Layout& s, const float* key) {
  return search<V8, M8>(s, key);
}
size_t search_sse(const Layout& s, const float* key) { return search<V4, M4>(s, key); }
SearchFn pick_search() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") ? search_avx2 : search_sse;
}
const SearchFn search_fn = pick_search();

size_t round_up(size_t n, size_t to) { return (n + to - 1) / to * to; }

}  // namespace

PoseSearch::PoseSearch(const std::vector<float>& basis, const std::vector<float>& keys, size_t K)
    : K_(K), I_(K ? basis.size() / K : 0), rows_(round_up(K, 32)) {
  const size_t N = K ? keys.size() / K : 0;
  if (N == 0) return;
  basis_.assign(I_ * rows_, 0.0f);
  for (size_t k = 0; k < K; ++k)
    for (size_t i = 0; i < I_; ++i) basis_[i * rows_ + k] = basis[k * I_ + i];
  std::vector<uint32_t> order(N);
  std::iota(order.begin(), order.end(), 0u);
  order_blocks(keys, K, order, 0, N);
  blocks_ = (N + kBlock - 1) / kBlock;
  box_blocks_ = round_up(blocks_, 8);
  keys_.assign(blocks_ * K * kBlock, kFar);
  frame_.assign(blocks_ * kBlock, UINT32_MAX);
  low_.assign(box_blocks_ * K, INFINITY);
  high_.assign(box_blocks_ * K, -INFINITY);
  for (size_t slot = 0; slot < N; ++slot) {
    const size_t b = slot / kBlock, i = slot % kBlock, n = order[slot];
    frame_[slot] = static_cast<uint32_t>(n);
    for (size_t k = 0; k < K; ++k) {
      const float v = keys[n * K + k];
      keys_[(b * K + k) * kBlock + i] = v;
      low_[k * box_blocks_ + b] = std::min(low_[k * box_blocks_ + b], v);
      high_[k * box_blocks_ + b] = std::max(high_[k * box_blocks_ + b], v);
    }
  }
  for (size_t k = 0; k < K; ++k)
    for (size_t b = blocks_; b < box_blocks_; ++b) low_[k * box_blocks_ + b] = high_[k * box_blocks_ + b] = kFar;
}

size_t PoseSearch::nearest(const float* key) const {
  if (blocks_ == 0) return 0;
  const Layout s{basis_.data(), I_, rows_, K_, keys_.data(), frame_.data(), low_.data(), high_.data(),
                 blocks_, box_blocks_};
  const size_t n = search_fn(s, key);
  return n == UINT32_MAX ? 0 : n;  // a query with NaN matches nothing: the plain scan's frame 0
}

}  // namespace motion
