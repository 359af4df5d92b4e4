#include "model/data/rotation.h"

#include <cmath>

namespace motion {

Mat3 identity() { return {1, 0, 0, 0, 1, 0, 0, 0, 1}; }

Mat3 axis_rotation(int axis, double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  switch (axis) {
    case 0: return {1, 0, 0, 0, c, -s, 0, s, c};
    case 1: return {c, 0, s, 0, 1, 0, -s, 0, c};
    default: return {c, -s, 0, s, c, 0, 0, 0, 1};
  }
}

Mat3 mul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  return r;
}

Mat3 transpose(const Mat3& m) { return {m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]}; }

Vec3 apply(const Mat3& m, const Vec3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

Mat3 euler_to_matrix(const std::array<int, 3>& axes, const Vec3& radians) {
  return mul(mul(axis_rotation(axes[0], radians[0]), axis_rotation(axes[1], radians[1])),
             axis_rotation(axes[2], radians[2]));
}

double unwrap(double angle, double near) {
  // The nearest whole number of turns by the 1.5 * 2^52 shift (exact below 2^51 turns; ties go to
  // even, where std::round goes away from zero: either is as near). std::round is a libm call
  // here (no SSE4.1 baseline), six per joint and frame of every stream.
  constexpr double kShift = 6755399441055744.0;
  const double turns = (near - angle) / (2 * kPi) + kShift;
  return angle + 2 * kPi * (turns - kShift);
}

Vec3 matrix_to_euler(const std::array<int, 3>& axes, const Mat3& m, const Vec3& near) {
  const int i = axes[0], j = axes[1], k = axes[2];
  // +1 for cyclic orders (XYZ, YZX, ZXY), -1 for the others.
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  auto at = [&](int r, int c) { return m[r * 3 + c]; };
  const double sb = std::fmax(-1.0, std::fmin(1.0, s * at(i, k)));
  Vec3 a{std::atan2(-s * at(j, k), at(k, k)), std::asin(sb), std::atan2(-s * at(i, j), at(i, i))};
  Vec3 b{a[0] + kPi, kPi - a[1], a[2] + kPi};
  double da = 0, db = 0;
  for (int n = 0; n < 3; ++n) {
    a[n] = unwrap(a[n], near[n]);
    b[n] = unwrap(b[n], near[n]);
    da += (a[n] - near[n]) * (a[n] - near[n]);
    db += (b[n] - near[n]) * (b[n] - near[n]);
  }
  return da <= db ? a : b;
}

Quat matrix_to_quat(const Mat3& m) {
  const double tr = m[0] + m[4] + m[8];
  Quat q;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    q = {0.25 * s, (m[7] - m[5]) / s, (m[2] - m[6]) / s, (m[3] - m[1]) / s};
  } else if (m[0] > m[4] && m[0] > m[8]) {
    const double s = std::sqrt(1.0 + m[0] - m[4] - m[8]) * 2;
    q = {(m[7] - m[5]) / s, 0.25 * s, (m[1] + m[3]) / s, (m[2] + m[6]) / s};
  } else if (m[4] > m[8]) {
    const double s = std::sqrt(1.0 + m[4] - m[0] - m[8]) * 2;
    q = {(m[2] - m[6]) / s, (m[1] + m[3]) / s, 0.25 * s, (m[5] + m[7]) / s};
  } else {
    const double s = std::sqrt(1.0 + m[8] - m[0] - m[4]) * 2;
    q = {(m[3] - m[1]) / s, (m[2] + m[6]) / s, (m[5] + m[7]) / s, 0.25 * s};
  }
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= n;
  return q;
}

Mat3 quat_to_matrix(const Quat& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

Quat slerp(const Quat& a, Quat b, double t) {
  double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (d < 0) {
    for (double& c : b) c = -c;
    d = -d;
  }
  Quat r;
  if (d > 0.9995) {  // nearly equal: lerp is accurate and avoids dividing by sin(~0)
    for (int n = 0; n < 4; ++n) r[n] = a[n] + t * (b[n] - a[n]);
  } else {
    const double th = std::acos(d), s = std::sin(th);
    const double wa = std::sin((1 - t) * th) / s, wb = std::sin(t * th) / s;
    for (int n = 0; n < 4; ++n) r[n] = wa * a[n] + wb * b[n];
  }
  const double n = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
  for (double& c : r) c /= n;
  return r;
}

}  // namespace motion
