#include "model/eval/interval.h"

#include <cmath>

#include "model/data/error.h"

namespace motion::eval {

Interval summarize(const std::vector<double>& values) {
  if (values.empty()) throw InvalidArgument("summarize: no replications");
  Interval r;
  r.n = static_cast<int>(values.size());
  for (double v : values) r.mean += v;
  r.mean /= r.n;
  if (r.n > 1) {
    double ss = 0;
    for (double v : values) ss += (v - r.mean) * (v - r.mean);
    r.half_width = 1.96 * std::sqrt(ss / (r.n - 1)) / std::sqrt(double(r.n));
  }
  return r;
}

}  // namespace motion::eval
