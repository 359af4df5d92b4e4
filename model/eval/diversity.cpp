#include "model/eval/diversity.h"

#include <cmath>
#include <random>
#include <string>

#include "model/data/error.h"

namespace motion::eval {

double diversity(const FeatureSet& features, int pairs, uint64_t seed) {
  const int n = features.count();
  if (n < 2) throw InvalidArgument("diversity: need at least 2 feature vectors, got " + std::to_string(n));
  if (pairs < 1) throw InvalidArgument("diversity: pairs must be >= 1, got " + std::to_string(pairs));
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> first(0, n - 1), second(0, n - 2);
  double total = 0;
  for (int p = 0; p < pairs; ++p) {
    const int i = first(rng);
    int j = second(rng);
    if (j >= i) ++j;  // uniform over the other n - 1 rows
    double sq = 0;
    for (int k = 0; k < features.dim; ++k) {
      const double d = double(features.row(i)[k]) - features.row(j)[k];
      sq += d * d;
    }
    total += std::sqrt(sq);
  }
  return total / pairs;
}

}  // namespace motion::eval
