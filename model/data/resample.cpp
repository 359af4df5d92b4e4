// Resampling to a target fps: rotations by quaternion slerp, translations linearly.
#include <cmath>

#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"

namespace motion {
namespace {

// Source frames per output frame; snapped to an integer when within 0.1% (".0083333" is 120 fps).
double step_of(const Motion& m, double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) throw InvalidArgument("resample: fps must be positive");
  const double ratio = 1.0 / (fps * m.frame_time);
  const double r = std::round(ratio);
  return (r >= 1 && std::fabs(ratio - r) < 1e-3 * ratio) ? r : ratio;
}

}  // namespace

int resample_phases(const Motion& motion, double fps) {
  const double step = step_of(motion, fps);
  return step >= 1 ? static_cast<int>(std::floor(step + 1e-9)) : 1;
}

Motion resample(const Motion& motion, double fps, int phase) {
  const double step = step_of(motion, fps);
  if (phase < 0) throw InvalidArgument("resample: phase must be >= 0");
  const Skeleton& sk = motion.skeleton;
  const int channels = sk.channel_count();
  Motion out;
  out.skeleton = sk;
  out.frame_time = 1.0 / fps;
  std::vector<std::array<int, 3>> axes(sk.joints.size());
  std::vector<bool> slerps(sk.joints.size());
  for (size_t j = 0; j < sk.joints.size(); ++j) slerps[j] = euler_axes(sk.joints[j], axes[j]);
  for (long long k = 0;; ++k) {
    const double s = phase + k * step;
    if (s > motion.frames - 1 + 1e-9) break;
    const int i = static_cast<int>(std::floor(s + 1e-9));
    const double w = s - i;
    const double* a = motion.frame(i);
    out.values.insert(out.values.end(), a, a + channels);
    ++out.frames;
    if (w < 1e-9 || i + 1 >= motion.frames) continue;  // on a source frame: copy it exactly
    const double* b = motion.frame(i + 1);
    double* o = out.frame(out.frames - 1);
    int base = 0;
    for (size_t j = 0; j < sk.joints.size(); ++j) {
      const Joint& joint = sk.joints[j];
      std::array<int, 3> rc{};
      int nr = 0;
      for (size_t c = 0; c < joint.channels.size(); ++c) {
        const int ch = base + static_cast<int>(c);
        o[ch] = a[ch] + w * (b[ch] - a[ch]);  // translations, and the reference for rotations
        if (is_rotation(joint.channels[c]) && nr < 3) rc[nr++] = ch;
      }
      if (slerps[j]) {
        const Vec3 ea{a[rc[0]] * kDegToRad, a[rc[1]] * kDegToRad, a[rc[2]] * kDegToRad};
        const Vec3 eb{b[rc[0]] * kDegToRad, b[rc[1]] * kDegToRad, b[rc[2]] * kDegToRad};
        const Quat q = slerp(matrix_to_quat(euler_to_matrix(axes[j], ea)), matrix_to_quat(euler_to_matrix(axes[j], eb)), w);
        const Vec3 near{o[rc[0]] * kDegToRad, o[rc[1]] * kDegToRad, o[rc[2]] * kDegToRad};
        const Vec3 e = matrix_to_euler(axes[j], quat_to_matrix(q), near);
        for (int n = 0; n < 3; ++n) o[rc[n]] = e[n] / kDegToRad;
      }
      base += static_cast<int>(joint.channels.size());
    }
  }
  return out;
}

}  // namespace motion
