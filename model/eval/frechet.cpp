#include "model/eval/frechet.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "model/data/error.h"

namespace motion::eval {
namespace {

constexpr double kSingularEps = 1e-6;

using Matrix = std::vector<double>;

Matrix multiply(int n, const Matrix& a, const Matrix& b) {
  Matrix c(static_cast<size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) {
      const double aik = a[i * n + k];
      for (int j = 0; j < n; ++j) c[i * n + j] += aik * b[k * n + j];
    }
  return c;
}

// V diag(sqrt(max(l, 0))) V^T of a symmetric matrix.
Matrix symmetric_sqrt(int n, const Matrix& m) {
  std::vector<double> values, vectors;
  symmetric_eigen(n, m, values, vectors);
  Matrix r(static_cast<size_t>(n) * n, 0.0);
  for (int k = 0; k < n; ++k) {
    const double s = std::sqrt(std::max(values[k], 0.0));
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) r[i * n + j] += vectors[i * n + k] * s * vectors[j * n + k];
  }
  return r;
}

double min_eigenvalue(int n, const Matrix& m) {
  std::vector<double> values, vectors;
  symmetric_eigen(n, m, values, vectors);
  return values.front();
}

}  // namespace

void symmetric_eigen(int n, std::vector<double> a, std::vector<double>& values,
                     std::vector<double>& vectors) {
  vectors.assign(static_cast<size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) vectors[i * n + i] = 1;
  double scale = 0;
  for (double v : a) scale += v * v;
  for (int sweep = 0; sweep < 100; ++sweep) {
    double off = 0;
    for (int p = 0; p < n; ++p)
      for (int q = p + 1; q < n; ++q) off += a[p * n + q] * a[p * n + q];
    if (off <= 1e-30 * scale || off == 0) break;
    for (int p = 0; p < n; ++p)
      for (int q = p + 1; q < n; ++q) {
        const double apq = a[p * n + q];
        if (apq == 0) continue;
        // Rotation that zeroes a[p][q] (Golub & Van Loan, symmetric Schur).
        const double theta = (a[q * n + q] - a[p * n + p]) / (2 * apq);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < n; ++k) {  // columns p, q
          const double akp = a[k * n + p], akq = a[k * n + q];
          a[k * n + p] = c * akp - s * akq;
          a[k * n + q] = s * akp + c * akq;
        }
        for (int k = 0; k < n; ++k) {  // rows p, q
          const double apk = a[p * n + k], aqk = a[q * n + k];
          a[p * n + k] = c * apk - s * aqk;
          a[q * n + k] = s * apk + c * aqk;
        }
        for (int k = 0; k < n; ++k) {
          const double vkp = vectors[k * n + p], vkq = vectors[k * n + q];
          vectors[k * n + p] = c * vkp - s * vkq;
          vectors[k * n + q] = s * vkp + c * vkq;
        }
      }
  }
  // Sort ascending, permuting the eigenvector columns alike.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int x, int y) { return a[x * n + x] < a[y * n + y]; });
  values.resize(n);
  std::vector<double> sorted(static_cast<size_t>(n) * n);
  for (int k = 0; k < n; ++k) {
    values[k] = a[order[k] * n + order[k]];
    for (int i = 0; i < n; ++i) sorted[i * n + k] = vectors[i * n + order[k]];
  }
  vectors = std::move(sorted);
}

Gaussian fit_gaussian(const FeatureSet& features) {
  const int n = features.count(), d = features.dim;
  if (d <= 0 || features.values.size() != static_cast<size_t>(n) * d)
    throw InvalidArgument("fit_gaussian: feature values are not a whole number of rows of dim " +
                          std::to_string(d));
  if (n < 2)
    throw InvalidArgument("fit_gaussian: need at least 2 feature vectors, got " + std::to_string(n));
  Gaussian g;
  g.dim = d;
  g.mean.assign(d, 0.0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) g.mean[j] += features.row(i)[j];
  for (double& m : g.mean) m /= n;
  g.covariance.assign(static_cast<size_t>(d) * d, 0.0);
  std::vector<double> centred(d);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) centred[j] = features.row(i)[j] - g.mean[j];
    for (int j = 0; j < d; ++j)
      for (int k = j; k < d; ++k) g.covariance[j * d + k] += centred[j] * centred[k];
  }
  for (int j = 0; j < d; ++j)
    for (int k = j; k < d; ++k) {
      g.covariance[j * d + k] /= (n - 1);
      g.covariance[k * d + j] = g.covariance[j * d + k];
    }
  return g;
}

double frechet_distance(const Gaussian& a, const Gaussian& b) {
  const int n = a.dim;
  const size_t nn = static_cast<size_t>(n) * n;
  if (n <= 0 || b.dim != n || a.mean.size() != static_cast<size_t>(n) ||
      b.mean.size() != static_cast<size_t>(n) || a.covariance.size() != nn ||
      b.covariance.size() != nn)
    throw InvalidArgument("frechet_distance: Gaussians of different or malformed dimensions (" +
                          std::to_string(a.dim) + " vs " + std::to_string(b.dim) + ")");
  Matrix s1 = a.covariance, s2 = b.covariance;
  if (min_eigenvalue(n, s1) < kSingularEps || min_eigenvalue(n, s2) < kSingularEps)
    for (int i = 0; i < n; ++i) {
      s1[i * n + i] += kSingularEps;
      s2[i * n + i] += kSingularEps;
    }
  double mean_term = 0, trace = 0;
  for (int i = 0; i < n; ++i) {
    const double d = a.mean[i] - b.mean[i];
    mean_term += d * d;
    trace += s1[i * n + i] + s2[i * n + i];
  }
  const Matrix h = symmetric_sqrt(n, s1);
  Matrix m = multiply(n, multiply(n, h, s2), h);
  for (int i = 0; i < n; ++i)  // symmetrise away rounding before the eigen-decomposition
    for (int j = i + 1; j < n; ++j) m[i * n + j] = m[j * n + i] = (m[i * n + j] + m[j * n + i]) / 2;
  std::vector<double> values, vectors;
  symmetric_eigen(n, m, values, vectors);
  double trace_sqrt = 0;
  for (double v : values) trace_sqrt += std::sqrt(std::max(v, 0.0));
  return std::max(0.0, mean_term + trace - 2 * trace_sqrt);
}

double frechet_distance(const FeatureSet& a, const FeatureSet& b) {
  return frechet_distance(fit_gaussian(a), fit_gaussian(b));
}

}  // namespace motion::eval
