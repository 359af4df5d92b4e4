#pragma once
// Frechet distance between Gaussians fitted to feature sets (FID, Heusel et al. 2017).
// Plain doubles: the matrices are 30 x 30, so an eigen-decomposition costs microseconds.
#include <cstddef>
#include <vector>

namespace motion::eval {

// A set of feature vectors: count x dim, row-major.
struct FeatureSet {
  int dim = 0;
  std::vector<float> values;
  int count() const { return dim > 0 ? static_cast<int>(values.size() / dim) : 0; }
  const float* row(int i) const { return values.data() + static_cast<size_t>(i) * dim; }
};

struct Gaussian {
  int dim = 0;
  std::vector<double> mean;        // dim
  std::vector<double> covariance;  // dim x dim, row-major, symmetric
};

// Mean and unbiased (n - 1) covariance. Throws InvalidArgument for fewer than 2 rows.
Gaussian fit_gaussian(const FeatureSet& features);

// ||mu1 - mu2||^2 + tr(S1 + S2 - 2 (S1^1/2 S2 S1^1/2)^1/2), the symmetric form, so every
// square root is of a symmetric positive semi-definite matrix. When either covariance is
// near-singular (an eigenvalue below 1e-6) 1e-6 I is added to both.
double frechet_distance(const Gaussian& a, const Gaussian& b);
double frechet_distance(const FeatureSet& a, const FeatureSet& b);

// Eigen-decomposition of a symmetric matrix (cyclic Jacobi): eigenvalues ascending, eigenvectors
// as the columns of `vectors` (n x n, row-major).
void symmetric_eigen(int n, std::vector<double> matrix, std::vector<double>& values,
                     std::vector<double>& vectors);

}  // namespace motion::eval
