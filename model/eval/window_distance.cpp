#include "model/eval/window_distance.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <cblas.h>

#include "model/data/error.h"

namespace motion::eval {

int WindowShape::span(double fps) const {
  return static_cast<int>(std::lround((samples - 1) * spacing_s * fps));
}

void PoseWindows::append(const PoseWindows& other) {
  if (other.count() == 0) return;
  if (dim && other.dim != dim) throw InvalidArgument("pose windows of different sizes cannot be pooled");
  dim = other.dim;
  start.insert(start.end(), other.start.begin(), other.start.end());
  values.insert(values.end(), other.values.begin(), other.values.end());
}

PoseWindows pose_windows(const BodyTrack& tr, const BodyPoints& bp, const Ground& ground, int first, int stride,
                         const WindowShape& shape) {
  const int up = bp.up_axis, a = (up + 1) % 3, b = (up + 2) % 3, J = bp.joints;
  const int span = shape.span(tr.fps);
  PoseWindows w;
  w.dim = shape.samples * J * 3;
  for (int t0 = std::max(0, first); t0 + span < tr.frames; t0 += std::max(1, stride)) {
    const float* root = tr.point(t0, bp.root);
    // Facing from the hip line, as motion_metrics' (up x (right hip - left hip)).
    const float *l = tr.point(t0, bp.left_hip), *r = tr.point(t0, bp.right_hip);
    double fa = -(r[b] - l[b]), fb = r[a] - l[a];
    const double n = std::hypot(fa, fb);
    if (n > 0) fa /= n, fb /= n;
    w.start.push_back(t0);
    for (int s = 0; s < shape.samples; ++s) {
      const int t = t0 + static_cast<int>(std::lround(s * shape.spacing_s * tr.fps));
      for (int j = 0; j < J; ++j) {
        const float* p = tr.point(t, j);
        const double da = p[a] - root[a], db = p[b] - root[b];
        w.values.push_back(static_cast<float>(da * fa + db * fb));   // forward
        w.values.push_back(static_cast<float>(-da * fb + db * fa));  // to the side
        w.values.push_back(static_cast<float>(p[up] - ground.floor));
      }
    }
  }
  return w;
}

std::vector<double> nearest_window_distances(const PoseWindows& q, const PoseWindows& pool, int separation,
                                             int reach) {
  std::vector<double> out(q.count(), std::numeric_limits<double>::quiet_NaN());
  if (q.count() == 0 || pool.count() == 0) return out;
  if (q.dim != pool.dim) throw InvalidArgument("pose windows of different sizes cannot be compared");
  const int D = q.dim, Q = q.count(), P = pool.count();
  auto sq = [D](const float* x) {
    double s = 0;
    for (int i = 0; i < D; ++i) s += double(x[i]) * x[i];
    return s;
  };
  std::vector<double> pool_sq(P);
  for (int p = 0; p < P; ++p) pool_sq[p] = sq(pool.window(p));
  // |x - y|^2 = |x|^2 + |y|^2 - 2 x.y, the dot products in blocks by one matrix product; the
  // nearest candidate's distance is then recomputed exactly (a loop's 1 mm would drown in
  // float rounding of |x|^2).
  constexpr int kBlock = 2048;
  std::vector<float> dots(static_cast<size_t>(Q) * kBlock);
  std::vector<double> best(Q, std::numeric_limits<double>::infinity());
  std::vector<int> best_index(Q, -1);
  for (int p0 = 0; p0 < P; p0 += kBlock) {
    const int n = std::min(kBlock, P - p0);
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, Q, n, D, 1.0f, q.values.data(), D, pool.window(p0), D, 0.0f,
                dots.data(), n);
    for (int i = 0; i < Q; ++i)
      for (int k = 0; k < n; ++k) {
        const int p = p0 + k;
        const int apart = std::abs(pool.start[p] - q.start[i]);
        if ((separation >= 0 && apart < separation) || (reach >= 0 && apart > reach)) continue;
        const double d = pool_sq[p] - 2.0 * dots[static_cast<size_t>(i) * n + k];
        if (d < best[i]) best[i] = d, best_index[i] = p;
      }
  }
  for (int i = 0; i < Q; ++i) {
    if (best_index[i] < 0) continue;
    const float *x = q.window(i), *y = pool.window(best_index[i]);
    double s = 0;
    for (int k = 0; k < D; ++k) s += double(x[k] - y[k]) * (x[k] - y[k]);
    out[i] = std::sqrt(s / D);
  }
  return out;
}

double median_of(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  if (v.size() % 2) return v[m];
  const double hi = v[m];
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + m));
}

}  // namespace motion::eval
