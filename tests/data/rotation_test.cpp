#include <gtest/gtest.h>

#include <random>
#include <vector>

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

// matrices_to_euler against matrix_to_euler one by one: random rotations of all six orders with
// random references, the gimbal poles (middle angle +-90 degrees), quarter and half turns (zero
// matrix entries, which go to libm), and a count that ends inside a vector of 8.
TEST(Rotation, ManyMatricesToEulerEqualOneByOne) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3.2, 3.2), mid(-1.6, 1.6), ref(-9, 9);
  const std::array<std::array<int, 3>, 6> orders = {{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  std::vector<std::array<int, 3>> axes;
  std::vector<Mat3> m;
  std::vector<Vec3> near;
  for (int n = 0; n < 1203; ++n) {
    const auto& order = orders[n % 6];
    Vec3 e{u(rng), mid(rng), u(rng)};
    if (n % 7 == 0) e = {kPi / 2 * (n % 5), (n % 3 - 1) * kPi / 2, kPi * (n % 4) / 2};
    axes.push_back(order);
    m.push_back(euler_to_matrix(order, e));
    near.push_back(n % 2 ? Vec3{ref(rng), ref(rng), ref(rng)} : Vec3{0, 0, 0});
  }
  std::vector<Vec3> many = near;
  matrices_to_euler(axes.data(), m.data(), many.data(), static_cast<int>(many.size()));
  double worst = 0;
  for (size_t n = 0; n < m.size(); ++n) {
    const Vec3 one = matrix_to_euler(axes[n], m[n], near[n]);
    for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(many[n][k] - one[k]));
  }
  EXPECT_LE(worst, 1e-14) << "radians";  // measured 1.8e-15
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
