#include "model/data/gait_clock.h"

#include <cmath>
#include <string>

#include "model/data/error.h"
#include "model/data/kinematics.h"

namespace motion {

int find_ankle(const Skeleton& sk, int side) {
  static const char* names[2][3] = {{"LeftFoot", "lFoot", "lfoot"}, {"RightFoot", "rFoot", "rfoot"}};
  for (const char* n : names[side])
    if (int j = sk.find(n); j >= 0) return j;
  throw InvalidArgument(std::string("the skeleton has no ") + (side ? "right" : "left") + " foot joint (looked for " +
                        names[side][0] + ", " + names[side][1] + ", " + names[side][2] + ")");
}

std::vector<double> stride_phase(const Motion& m) {
  const Skeleton& sk = m.skeleton;
  const int ankle[2] = {find_ankle(sk, 0), find_ankle(sk, 1)};
  int hip[2];
  for (int side = 0; side < 2; ++side) {
    const int knee = sk.joints[ankle[side]].parent;
    hip[side] = knee >= 0 ? sk.joints[knee].parent : -1;
    if (hip[side] < 0) throw InvalidArgument("stride phase: the " + sk.joints[ankle[side]].name + " has no hip above its knee");
  }
  // The left ankle's lead along the facing, horizontal (y up).
  std::vector<double> lead(m.frames);
  std::vector<Mat3> rot;
  std::vector<Vec3> pos;
  for (int f = 0; f < m.frames; ++f) {
    forward_kinematics(sk, m.frame(f), rot, pos);
    const Vec3 &l = pos[hip[0]], &r = pos[hip[1]];
    // up x (r - l) with up = y: (dz, 0, -dx).
    double fx = r[2] - l[2], fz = -(r[0] - l[0]);
    const double n = std::hypot(fx, fz);
    if (n > 0) fx /= n, fz /= n;
    lead[f] = (pos[ankle[0]][0] - pos[ankle[1]][0]) * fx + (pos[ankle[0]][2] - pos[ankle[1]][2]) * fz;
  }
  double mean = 0, square = 0;
  for (double v : lead) mean += v / m.frames;
  for (double& v : lead) v -= mean, square += v * v / m.frames;
  const double h = 0.2 * std::sqrt(square);
  // Crossings with hysteresis: times (fractional frames) and whether each rises.
  std::vector<double> time;
  std::vector<bool> rises;
  int side = 0;  // the side of the band the lead was last beyond: +1, -1, 0 not yet
  int last_sign_change = -1;
  for (int f = 0; f < m.frames; ++f) {
    if (f > 0 && (lead[f - 1] <= 0) != (lead[f] <= 0)) last_sign_change = f - 1;
    const int now = lead[f] > h ? 1 : lead[f] < -h ? -1 : 0;
    if (now == 0 || now == side) continue;
    if (side != 0 && last_sign_change >= 0) {
      const int i = last_sign_change;
      time.push_back(i + lead[i] / (lead[i] - lead[i + 1]));
      rises.push_back(now > 0);
    }
    side = now;
  }
  if (time.size() < 2)
    throw InvalidArgument("stride phase: the feet pass each other " + std::to_string(time.size()) + " time(s) in " +
                          std::to_string(m.frames) + " frames; a gait clock needs at least two");
  // Phase at the crossings: 0 or pi at the first, then pi further at each.
  std::vector<double> at(time.size());
  at[0] = rises[0] ? 0 : M_PI;
  for (size_t k = 1; k < at.size(); ++k) at[k] = at[k - 1] + M_PI;
  const double rate = (at.back() - at.front()) / (time.back() - time.front());
  std::vector<double> phase(m.frames);
  size_t k = 0;
  for (int f = 0; f < m.frames; ++f) {
    while (k + 1 < time.size() && time[k + 1] <= f) ++k;
    if (f <= time.front()) phase[f] = at.front() - rate * (time.front() - f);
    else if (f >= time.back()) phase[f] = at.back() + rate * (f - time.back());
    else phase[f] = at[k] + (at[k + 1] - at[k]) * (f - time[k]) / (time[k + 1] - time[k]);
  }
  return phase;
}

void set_gait_clock(const FeatureLayout& layout, const Motion& motion, FeatureClip& clip) {
  if (layout.clock < 0) return;
  const std::vector<double> phase = stride_phase(motion);
  for (int f = 0; f < clip.frames; ++f) {
    float* x = clip.values.data() + static_cast<size_t>(f) * clip.dim + layout.clock;
    x[0] = static_cast<float>(std::sin(phase[f]));
    x[1] = static_cast<float>(std::cos(phase[f]));
  }
}

}  // namespace motion
