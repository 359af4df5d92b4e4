#pragma once
// Replicated measurements: mean and 95% interval half-width 1.96 std / sqrt(n).
#include <vector>

namespace motion::eval {

struct Interval {
  double mean = 0;
  double half_width = 0;  // 1.96 * sample std (n - 1) / sqrt(n); 0 for one replication
  int n = 0;
};

// Throws InvalidArgument for an empty list.
Interval summarize(const std::vector<double>& replications);

}  // namespace motion::eval
