#include <algorithm>
#include <cmath>

#include "model/data/error.h"
#include "model/data/features.h"

namespace motion {

Normalizer Normalizer::fit(const std::vector<FeatureClip>& clips, float std_floor) {
  if (clips.empty()) throw InvalidArgument("normalizer: no clips to fit");
  if (!(std_floor > 0)) throw InvalidArgument("normalizer: std floor must be positive");
  const int dim = clips[0].dim;
  std::vector<double> sum(dim, 0), sq(dim, 0), lo(dim, INFINITY), hi(dim, -INFINITY);
  double n = 0;
  for (const FeatureClip& c : clips) {
    if (c.dim != dim) throw InvalidArgument("normalizer: clips of different dimension");
    for (int f = 0; f < c.frames; ++f) {
      const float* x = c.frame(f);
      for (int d = 0; d < dim; ++d) {
        sum[d] += x[d];
        sq[d] += static_cast<double>(x[d]) * x[d];
        lo[d] = std::min(lo[d], static_cast<double>(x[d]));
        hi[d] = std::max(hi[d], static_cast<double>(x[d]));
      }
    }
    n += c.frames;
  }
  if (n == 0) throw InvalidArgument("normalizer: clips have no frames");
  Normalizer z;
  z.mean.resize(dim);
  z.std.resize(dim);
  z.constant.resize(dim);
  for (int d = 0; d < dim; ++d) {
    const double mean = sum[d] / n;
    const double var = std::max(0.0, sq[d] / n - mean * mean);
    z.mean[d] = static_cast<float>(mean);
    z.std[d] = std::max(static_cast<float>(std::sqrt(var)), std_floor);
    z.constant[d] = hi[d] - lo[d] <= kConstantRange;
  }
  return z;
}

void Normalizer::normalize(std::vector<float>& v) const {
  const size_t dim = mean.size();
  if (dim == 0 || v.size() % dim) throw InvalidArgument("normalize: value count is not a multiple of the dimension");
  // Frame by frame: i % dim is an integer division per value (every streamed frame comes here).
  for (size_t f = 0; f < v.size(); f += dim)
    for (size_t d = 0; d < dim; ++d) v[f + d] = constant[d] ? 0.0f : (v[f + d] - mean[d]) / std[d];
}

void Normalizer::denormalize(std::vector<float>& v) const {
  const size_t dim = mean.size();
  if (dim == 0 || v.size() % dim) throw InvalidArgument("denormalize: value count is not a multiple of the dimension");
  for (size_t f = 0; f < v.size(); f += dim)
    for (size_t d = 0; d < dim; ++d) v[f + d] = denormalized(d, v[f + d]);
}

}  // namespace motion
