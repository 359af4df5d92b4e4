#include "model/eval/diversity.h"

#include <cmath>

#include <gtest/gtest.h>

#include "model/data/error.h"
#include "model/eval/interval.h"

namespace motion::eval {
namespace {

TEST(Diversity, TwoPointsIsTheirDistance) {
  // With two rows every pair is (0, 1) or (1, 0): the mean is exactly their distance, 5.
  const FeatureSet f{2, {0, 0, 3, 4}};
  EXPECT_DOUBLE_EQ(diversity(f, 200, 1), 5.0);
}

TEST(Diversity, EquilateralTriangleAndSquare) {
  // Three vertices of an equilateral triangle of side 2: every distinct pair is 2 apart.
  const FeatureSet tri{2, {0, 0, 2, 0, 1, float(std::sqrt(3.0))}};
  EXPECT_NEAR(diversity(tri, 200, 3), 2.0, 1e-6);
  // Unit square: of the 3 partners of each corner, 2 are at 1 and 1 at sqrt(2); uniform pairs
  // average (2 + sqrt 2) / 3 in expectation, within sampling error for 20,000 pairs.
  const FeatureSet sq{2, {0, 0, 1, 0, 1, 1, 0, 1}};
  EXPECT_NEAR(diversity(sq, 20000, 4), (2 + std::sqrt(2.0)) / 3, 0.01);
}

TEST(Diversity, SeededAndReproducible) {
  FeatureSet f{3, {}};
  for (int i = 0; i < 300; ++i) f.values.insert(f.values.end(), {float(i % 7), float(i % 11), float(i % 13)});
  EXPECT_DOUBLE_EQ(diversity(f, 200, 9), diversity(f, 200, 9));
  EXPECT_NE(diversity(f, 200, 9), diversity(f, 200, 10));
}

TEST(Diversity, RejectsTooFewRows) {
  EXPECT_THROW(diversity(FeatureSet{2, {1, 2}}, 200, 1), InvalidArgument);
  EXPECT_THROW(diversity(FeatureSet{2, {1, 2, 3, 4}}, 0, 1), InvalidArgument);
}

TEST(Interval, MeanAndNinetyFivePercent) {
  const Interval r = summarize({1, 2, 3, 4});
  EXPECT_DOUBLE_EQ(r.mean, 2.5);
  // sample std = sqrt(5/3); half width = 1.96 * that / sqrt(4)
  EXPECT_NEAR(r.half_width, 1.96 * std::sqrt(5.0 / 3.0) / 2, 1e-12);
  EXPECT_EQ(summarize({7}).half_width, 0);
  EXPECT_THROW(summarize({}), InvalidArgument);
}

}  // namespace
}  // namespace motion::eval
