#include <gtest/gtest.h>

#include <random>

#include "model/data/rotation.h"

namespace motion {
namespace {

TEST(Rotation, EulerRoundTripForAllSixOrders) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3, 3), mid(-1.4, 1.4);
  const std::array<std::array<int, 3>, 6> orders = {{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& axes : orders) {
    for (int n = 0; n < 200; ++n) {
      const Vec3 e{u(rng), mid(rng), u(rng)};
      const Vec3 back = matrix_to_euler(axes, euler_to_matrix(axes, e), e);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[k], e[k], 1e-9);
      // Any reference gives the same rotation.
      const Mat3 a = euler_to_matrix(axes, e), b = euler_to_matrix(axes, matrix_to_euler(axes, a, {0, 0, 0}));
      for (int k = 0; k < 9; ++k) EXPECT_NEAR(a[k], b[k], 1e-9);
    }
  }
}

TEST(Rotation, NearestSolutionFollowsTheReference) {
  const std::array<int, 3> zyx = {2, 1, 0};
  // 350 degrees about z is -10 degrees; near 6 rad it stays near 6 rad.
  const Vec3 e = matrix_to_euler(zyx, axis_rotation(2, -10 * kDegToRad), {6.0, 0, 0});
  EXPECT_NEAR(e[0], 350 * kDegToRad, 1e-9);
  EXPECT_NEAR(unwrap(0.1, 2 * kPi), 2 * kPi + 0.1, 1e-12);
}

TEST(Rotation, QuaternionsAndSlerp) {
  const Mat3 a = axis_rotation(1, 0.2), b = axis_rotation(1, 1.0);
  const Quat half = slerp(matrix_to_quat(a), matrix_to_quat(b), 0.5);
  const Mat3 m = quat_to_matrix(half), want = axis_rotation(1, 0.6);
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(m[k], want[k], 1e-12);
  // Shortest path: q and -q are the same rotation.
  Quat nb = matrix_to_quat(b);
  for (double& c : nb) c = -c;
  const Mat3 m2 = quat_to_matrix(slerp(matrix_to_quat(a), nb, 0.5));
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(m2[k], want[k], 1e-12);
}

}  // namespace
}  // namespace motion
