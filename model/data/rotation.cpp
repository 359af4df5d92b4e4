#include "model/data/rotation.h"

#include <algorithm>
#include <cmath>

// GCC 12's AVX-512 intrinsics warn -Wmaybe-uninitialized inside their own header (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include "model/data/cpu.h"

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

namespace {

// The two atan2 arguments and the asin argument of matrix_to_euler: angle 0 = atan2(y0, x0),
// angle 1 = asin(sb), angle 2 = atan2(y2, x2).
struct EulerTerms {
  double y0, x0, sb, y2, x2;
};
EulerTerms euler_terms(const std::array<int, 3>& axes, const Mat3& m) {
  const int i = axes[0], j = axes[1], k = axes[2];
  // +1 for cyclic orders (XYZ, YZX, ZXY), -1 for the others.
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  auto at = [&](int r, int c) { return m[r * 3 + c]; };
  return {-s * at(j, k), at(k, k), std::fmax(-1.0, std::fmin(1.0, s * at(i, k))), -s * at(i, j), at(i, i)};
}

// Of the two angle triples of one rotation, shifted by whole turns, the one closest to `near`.
Vec3 nearest_triple(Vec3 a, const Vec3& near) {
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

}  // namespace

Vec3 matrix_to_euler(const std::array<int, 3>& axes, const Mat3& m, const Vec3& near) {
  const EulerTerms t = euler_terms(axes, m);
  return nearest_triple({std::atan2(t.y0, t.x0), std::asin(t.sb), std::atan2(t.y2, t.x2)}, near);
}

namespace {

// atan(x) for 8 doubles: Cephes' atan (range reduced to |x| <= 0.66 by atan(x) = pi/2 - atan(1/x)
// and pi/4 + atan((x-1)/(x+1)), then a rational function), within 2 ulp of libm's.
__attribute__((target("avx512f"))) __m512d atan_avx512(__m512d x) {
  const __m512d ax = _mm512_abs_pd(x);
  const __mmask8 big = _mm512_cmp_pd_mask(ax, _mm512_set1_pd(2.41421356237309504880), _CMP_GT_OQ);
  const __mmask8 mid = static_cast<__mmask8>(_mm512_cmp_pd_mask(ax, _mm512_set1_pd(0.66), _CMP_GT_OQ) & ~big);
  const __m512d one = _mm512_set1_pd(1.0);
  __m512d r = ax, base = _mm512_setzero_pd(), more = _mm512_setzero_pd();
  r = _mm512_mask_div_pd(r, mid, _mm512_sub_pd(ax, one), _mm512_add_pd(ax, one));
  r = _mm512_mask_div_pd(r, big, _mm512_set1_pd(-1.0), ax);
  base = _mm512_mask_mov_pd(base, mid, _mm512_set1_pd(kPi / 4));
  base = _mm512_mask_mov_pd(base, big, _mm512_set1_pd(kPi / 2));
  more = _mm512_mask_mov_pd(more, mid, _mm512_set1_pd(0.5 * 6.123233995736765886130e-17));
  more = _mm512_mask_mov_pd(more, big, _mm512_set1_pd(6.123233995736765886130e-17));
  const __m512d z = _mm512_mul_pd(r, r);
  __m512d p = _mm512_set1_pd(-8.750608600031904122785e-1), q = _mm512_add_pd(z, _mm512_set1_pd(2.485846490142306297962e1));
  for (double c : {-1.615753718733365076637e1, -7.500855792314704667340e1, -1.228866684490136173410e2,
                   -6.485021904942025371773e1})
    p = _mm512_fmadd_pd(p, z, _mm512_set1_pd(c));
  for (double c : {1.650270098316988542046e2, 4.328810604912902668951e2, 4.853903996359136964868e2,
                   1.945506571482613964425e2})
    q = _mm512_fmadd_pd(q, z, _mm512_set1_pd(c));
  const __m512d t = _mm512_add_pd(_mm512_fmadd_pd(r, _mm512_div_pd(_mm512_mul_pd(z, p), q), r), more);
  const __m512d res = _mm512_add_pd(base, t);
  const __mmask8 negative = _mm512_cmp_pd_mask(x, _mm512_setzero_pd(), _CMP_LT_OQ);
  return _mm512_mask_sub_pd(res, negative, _mm512_setzero_pd(), res);
}

// atan2 of 8 pairs where x and y are nonzero and finite (the caller takes the rest to libm).
__attribute__((target("avx512f"))) __m512d atan2_avx512(__m512d y, __m512d x) {
  __m512d a = atan_avx512(_mm512_div_pd(y, x));
  const __mmask8 left = _mm512_cmp_pd_mask(x, _mm512_setzero_pd(), _CMP_LT_OQ);
  const __mmask8 below = _mm512_cmp_pd_mask(y, _mm512_setzero_pd(), _CMP_LT_OQ);
  const __m512d turn = _mm512_mask_mov_pd(_mm512_set1_pd(kPi), below, _mm512_set1_pd(-kPi));
  return _mm512_mask_add_pd(a, left, a, turn);
}

__attribute__((target("avx512f"))) void angles_avx512(const EulerTerms* t, Vec3* raw, int n) {
  for (int b = 0; b < n; b += 8) {
    const int count = std::min(8, n - b);
    alignas(64) double v[5][8] = {};
    for (int l = 0; l < count; ++l) {
      const EulerTerms& e = t[b + l];
      v[0][l] = e.y0, v[1][l] = e.x0, v[2][l] = e.sb, v[3][l] = e.y2, v[4][l] = e.x2;
    }
    const __m512d sb = _mm512_load_pd(v[2]), one = _mm512_set1_pd(1.0);
    // asin(s) = atan2(s, sqrt((1 - s)(1 + s))), which keeps its digits as |s| nears 1.
    const __m512d cb = _mm512_sqrt_pd(_mm512_mul_pd(_mm512_sub_pd(one, sb), _mm512_add_pd(one, sb)));
    alignas(64) double out[3][8];
    _mm512_store_pd(out[0], atan2_avx512(_mm512_load_pd(v[0]), _mm512_load_pd(v[1])));
    _mm512_store_pd(out[1], atan2_avx512(sb, cb));
    _mm512_store_pd(out[2], atan2_avx512(_mm512_load_pd(v[3]), _mm512_load_pd(v[4])));
    for (int l = 0; l < count; ++l) {
      const EulerTerms& e = t[b + l];
      // Zeros, infinities and NaN (a zero argument's sign decides atan2's result) to libm.
      auto plain = [](double a, double c) { return std::isfinite(a) && std::isfinite(c) && a != 0 && c != 0; };
      raw[b + l] = {plain(e.y0, e.x0) ? out[0][l] : std::atan2(e.y0, e.x0),
                    plain(e.sb, out[1][l]) && std::abs(e.sb) < 1 ? out[1][l] : std::asin(e.sb),
                    plain(e.y2, e.x2) ? out[2][l] : std::atan2(e.y2, e.x2)};
    }
  }
}

}  // namespace

void matrices_to_euler(const std::array<int, 3>* axes, const Mat3* m, Vec3* angles, int n) {
  if (!cpu_has_avx512()) {
    for (int i = 0; i < n; ++i) angles[i] = matrix_to_euler(axes[i], m[i], angles[i]);
    return;
  }
  constexpr int kChunk = 64;  // on the stack: nothing allocated per frame
  EulerTerms terms[kChunk];
  Vec3 raw[kChunk];
  for (int i0 = 0; i0 < n; i0 += kChunk) {
    const int count = std::min(kChunk, n - i0);
    for (int i = 0; i < count; ++i) terms[i] = euler_terms(axes[i0 + i], m[i0 + i]);
    angles_avx512(terms, raw, count);
    for (int i = 0; i < count; ++i) angles[i0 + i] = nearest_triple(raw[i], angles[i0 + i]);
  }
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
