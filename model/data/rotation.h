#pragma once
// Small rotation toolkit for kinematics, features and resampling (doubles, column vectors).
// Euler angles follow BVH: channels "Zrotation Yrotation Xrotation" mean R = Rz * Ry * Rx.
#include <array>

namespace motion {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<double, 9>;  // row-major
using Quat = std::array<double, 4>;  // w x y z, unit

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180;

Mat3 identity();
Mat3 axis_rotation(int axis, double radians);  // axis 0 = x, 1 = y, 2 = z
Mat3 mul(const Mat3& a, const Mat3& b);
Mat3 transpose(const Mat3& m);
Vec3 apply(const Mat3& m, const Vec3& v);

// R = R_axes[0](a[0]) * R_axes[1](a[1]) * R_axes[2](a[2]).
Mat3 euler_to_matrix(const std::array<int, 3>& axes, const Vec3& radians);
// The inverse for three distinct axes: of the two angle triples giving `m` (each shifted by
// multiples of 2*pi) the one closest to `near`, so sequences stay continuous.
Vec3 matrix_to_euler(const std::array<int, 3>& axes, const Mat3& m, const Vec3& near);
// matrix_to_euler of n rotations, angles[i] holding its `near` on entry and the result after:
// on AVX-512 the atan2 and asin of 8 at a time (within a few ulp of libm's), else one by one.
void matrices_to_euler(const std::array<int, 3>* axes, const Mat3* m, Vec3* angles, int n);

Quat matrix_to_quat(const Mat3& m);
Mat3 quat_to_matrix(const Quat& q);
Quat slerp(const Quat& a, Quat b, double t);  // shortest path

// `angle` shifted by a multiple of 2*pi to lie within pi of `near`.
double unwrap(double angle, double near);

}  // namespace motion
