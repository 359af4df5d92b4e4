#pragma once
// Vector arithmetic on Vec3 for kinematics code (its own namespace: several files keep local
// helpers of the same names).
#include <algorithm>
#include <cmath>

#include "model/data/rotation.h"

namespace motion::vec {

inline Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline double length(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline Vec3 unit(const Vec3& a) {
  const double n = length(a);
  return n > 0 ? scale(a, 1 / n) : a;
}
inline double angle_between(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(dot(unit(a), unit(b)), -1.0, 1.0));
}
// Rodrigues; `axis` of unit length.
inline Mat3 axis_angle(const Vec3& axis, double radians) {
  const double c = std::cos(radians), s = std::sin(radians), t = 1 - c;
  const double x = axis[0], y = axis[1], z = axis[2];
  return {t * x * x + c,     t * x * y - s * z, t * x * z + s * y,
          t * x * y + s * z, t * y * y + c,     t * y * z - s * x,
          t * x * z - s * y, t * y * z + s * x, t * z * z + c};
}
// The rotation taking direction a onto direction b by the shortest arc.
inline Mat3 rotation_between(const Vec3& a, const Vec3& b) {
  const Vec3 axis = cross(a, b);
  const double n = length(axis);
  if (n < 1e-12) return identity();
  return axis_angle(scale(axis, 1 / n), angle_between(a, b));
}

}  // namespace motion::vec
