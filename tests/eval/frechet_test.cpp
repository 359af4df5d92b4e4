#include "model/eval/frechet.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "model/data/error.h"

namespace motion::eval {
namespace {

// n draws of a Gaussian with mean `mu` and covariance L L^T (L lower-triangular, row-major).
FeatureSet sample(int n, const std::vector<double>& mu, const std::vector<double>& chol, uint64_t seed) {
  const int d = static_cast<int>(mu.size());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  FeatureSet f;
  f.dim = d;
  std::vector<double> z(d);
  for (int i = 0; i < n; ++i) {
    for (double& v : z) v = normal(rng);
    for (int r = 0; r < d; ++r) {
      double x = mu[r];
      for (int k = 0; k <= r; ++k) x += chol[r * d + k] * z[k];
      f.values.push_back(static_cast<float>(x));
    }
  }
  return f;
}

Gaussian gaussian(std::vector<double> mean, std::vector<double> cov) {
  return Gaussian{static_cast<int>(mean.size()), std::move(mean), std::move(cov)};
}

TEST(Frechet, SetWithItselfIsZero) {
  std::vector<double> chol(30 * 30, 0.0);
  for (int i = 0; i < 30; ++i)
    for (int k = 0; k <= i; ++k) chol[i * 30 + k] = (i == k) ? 0.5 + 0.02 * i : 0.1 * std::sin(i + 3.0 * k);
  const FeatureSet f = sample(500, std::vector<double>(30, 0.3), chol, 7);
  EXPECT_NEAR(frechet_distance(f, f), 0.0, 1e-6);
}

TEST(Frechet, UnbiasedCovariance) {
  FeatureSet f{1, {1, 2, 3, 4}};
  const Gaussian g = fit_gaussian(f);
  EXPECT_DOUBLE_EQ(g.mean[0], 2.5);
  EXPECT_DOUBLE_EQ(g.covariance[0], 5.0 / 3.0);  // sum of squares 5 over n - 1 = 3
}

TEST(Frechet, DiagonalClosedForm) {
  // Commuting covariances: |mu1 - mu2|^2 + sum (sqrt(a_i) - sqrt(b_i))^2.
  const Gaussian a = gaussian({0, 1, 2}, {4, 0, 0, 0, 1, 0, 0, 0, 9});
  const Gaussian b = gaussian({1, 1, 0}, {1, 0, 0, 0, 1, 0, 0, 0, 16});
  EXPECT_NEAR(frechet_distance(a, b), 1 + 4 + (2 - 1) * (2 - 1) + 0 + (3 - 4) * (3 - 4), 1e-9);
}

TEST(Frechet, NonCommutingTwoByTwoClosedForm) {
  // For 2x2 SPD S1, S2: tr sqrt(S1^1/2 S2 S1^1/2) = sqrt(tr(S1 S2) + 2 sqrt(det S1 det S2)).
  const std::vector<double> s1 = {2, 0.8, 0.8, 1}, s2 = {1, -0.3, -0.3, 3};
  const double tr12 = s1[0] * s2[0] + s1[1] * s2[2] + s1[2] * s2[1] + s1[3] * s2[3];
  const double det1 = s1[0] * s1[3] - s1[1] * s1[2], det2 = s2[0] * s2[3] - s2[1] * s2[2];
  const double expected = (0.5 * 0.5 + 2.0 * 2.0) + (3 + 4) - 2 * std::sqrt(tr12 + 2 * std::sqrt(det1 * det2));
  EXPECT_NEAR(frechet_distance(gaussian({0.5, 0}, s1), gaussian({0, 2}, s2)), expected, 1e-9);
}

TEST(Frechet, SamplesApproachTheClosedForm) {
  // Two 2-D Gaussians with known parameters: sample estimates converge to the closed form.
  const std::vector<double> l1 = {1.2, 0, 0.5, 0.7}, l2 = {0.6, 0, -0.4, 1.5};
  auto cov = [](const std::vector<double>& l) {
    return std::vector<double>{l[0] * l[0], l[0] * l[2], l[0] * l[2], l[2] * l[2] + l[3] * l[3]};
  };
  const double exact = frechet_distance(gaussian({0, 0}, cov(l1)), gaussian({1, -1}, cov(l2)));
  const double estimate =
      frechet_distance(sample(200000, {0, 0}, l1, 1), sample(200000, {1, -1}, l2, 2));
  EXPECT_NEAR(estimate, exact, 0.02 * exact);
}

TEST(Frechet, NearSingularCovarianceStaysFinite) {
  // Rank-1 covariances (all rows on a line): the 1e-6 I regularisation keeps the result finite.
  FeatureSet a{2, {}}, b{2, {}};
  for (int i = 0; i < 50; ++i) {
    a.values.insert(a.values.end(), {float(i), float(2 * i)});
    b.values.insert(b.values.end(), {float(i) + 1, float(-i)});
  }
  const double d = frechet_distance(a, b);
  EXPECT_TRUE(std::isfinite(d));
  EXPECT_GT(d, 0);
}

TEST(Frechet, EigenDecompositionReconstructs) {
  const int n = 4;
  const std::vector<double> m = {4, 1, 0.5, 0, 1, 3, 0.2, 0.1, 0.5, 0.2, 2, 0.3, 0, 0.1, 0.3, 1};
  std::vector<double> values, vectors;
  symmetric_eigen(n, m, values, vectors);
  for (int i = 0; i + 1 < n; ++i) EXPECT_LE(values[i], values[i + 1]);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double r = 0;
      for (int k = 0; k < n; ++k) r += vectors[i * n + k] * values[k] * vectors[j * n + k];
      EXPECT_NEAR(r, m[i * n + j], 1e-12);
    }
}

TEST(Frechet, RejectsBadInput) {
  EXPECT_THROW(fit_gaussian(FeatureSet{3, {1, 2, 3}}), InvalidArgument);
  EXPECT_THROW(fit_gaussian(FeatureSet{3, {1, 2, 3, 4}}), InvalidArgument);
  EXPECT_THROW(frechet_distance(gaussian({0}, {1}), gaussian({0, 0}, {1, 0, 0, 1})), InvalidArgument);
}

}  // namespace
}  // namespace motion::eval
