#include "model/eval/kinematic_checks.h"

#include <algorithm>
#include <cmath>

#include "model/data/error.h"

namespace motion::eval {
namespace {

double norm3(const float* a, const float* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

void check_feet(const FootJoints& feet, int joints) {
  for (int f : feet.feet)
    if (f < 0 || f >= joints)
      throw InvalidArgument("foot joint index " + std::to_string(f) + " outside the skeleton's " +
                            std::to_string(joints) + " joints");
  if (feet.up_axis < 0 || feet.up_axis > 2) throw InvalidArgument("up axis must be 0, 1 or 2");
}

}  // namespace

MotionSamples motion_samples(const std::vector<PositionClip>& clips, double fps, const FootJoints& feet) {
  MotionSamples s;
  if (clips.empty()) return s;
  const int joints = clips.front().joints;
  check_feet(feet, joints);
  s.speed.resize(joints);
  s.acceleration.resize(joints);
  for (const PositionClip& c : clips) {
    if (c.joints != joints)
      throw InvalidArgument("motion_samples: clip " + c.trial + " has " + std::to_string(c.joints) +
                            " joints, expected " + std::to_string(joints));
    for (int t = 0; t < c.frames; ++t) {
      for (int f : feet.feet) s.foot_height.push_back(c.frame(t)[f * 3 + feet.up_axis]);
      for (int j = 0; j < joints; ++j) {
        const float* p = c.frame(t) + j * 3;
        if (t + 1 < c.frames) s.speed[j].push_back(static_cast<float>(norm3(c.frame(t + 1) + j * 3, p) * fps));
        if (t >= 1 && t + 1 < c.frames) {
          const float* prev = c.frame(t - 1) + j * 3;
          const float* next = c.frame(t + 1) + j * 3;
          double sq = 0;
          for (int k = 0; k < 3; ++k) {
            const double a = (double(next[k]) - 2.0 * p[k] + prev[k]) * fps * fps;
            sq += a * a;
          }
          s.acceleration[j].push_back(static_cast<float>(std::sqrt(sq)));
        }
      }
    }
  }
  return s;
}

double wasserstein1(std::vector<float> a, std::vector<float> b) {
  if (a.empty() || b.empty()) return 0;
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  // Integrate |F_a^-1(q) - F_b^-1(q)| over q in [0, 1], stepping through both sets of jumps.
  const double na = a.size(), nb = b.size();
  size_t i = 0, j = 0;
  double q = 0, total = 0;
  while (i < a.size() && j < b.size()) {
    const double qa = (i + 1) / na, qb = (j + 1) / nb;
    const double next = std::min(qa, qb);
    total += (next - q) * std::abs(double(a[i]) - b[j]);
    q = next;
    if (qa <= next) ++i;
    if (qb <= next) ++j;
  }
  return total;
}

DistributionDistance distribution_distance(const MotionSamples& c, const MotionSamples& real) {
  DistributionDistance d;
  if (c.speed.size() != real.speed.size())
    throw InvalidArgument("distribution_distance: " + std::to_string(c.speed.size()) + " joints vs " +
                          std::to_string(real.speed.size()) + " in the real motion");
  const size_t joints = c.speed.size();
  size_t count = 0;
  for (size_t j = 0; j < joints; ++j) {
    d.speed += wasserstein1(c.speed[j], real.speed[j]);
    d.acceleration += wasserstein1(c.acceleration[j], real.acceleration[j]);
    for (float v : c.speed[j]) d.mean_speed += v;
    count += c.speed[j].size();
  }
  if (joints) {
    d.speed /= joints;
    d.acceleration /= joints;
  }
  if (count) d.mean_speed /= count;
  return d;
}

double floor_height(const MotionSamples& real) {
  if (real.foot_height.empty()) throw InvalidArgument("floor_height: no foot heights in the real motion");
  std::vector<float> h = real.foot_height;
  const size_t k = static_cast<size_t>(0.02 * (h.size() - 1));
  std::nth_element(h.begin(), h.begin() + k, h.end());
  return h[k];
}

Skating foot_skating(const std::vector<PositionClip>& clips, double fps, const FootJoints& feet,
                     double floor, double contact_height) {
  Skating s;
  const int up = feet.up_axis, a = (up + 1) % 3, b = (up + 2) % 3;
  size_t foot_frames = 0, contact = 0;
  for (const PositionClip& c : clips) {
    check_feet(feet, c.joints);
    for (int t = 0; t + 1 < c.frames; ++t)
      for (int f : feet.feet) {
        const float* p = c.frame(t) + f * 3;
        const float* n = c.frame(t + 1) + f * 3;
        ++foot_frames;
        // In contact at both ends of the step: the foot should not slide.
        if (p[up] - floor > contact_height || n[up] - floor > contact_height) continue;
        ++contact;
        s.contact_speed += std::hypot(double(n[a]) - p[a], double(n[b]) - p[b]) * fps;
      }
  }
  if (contact) s.contact_speed /= contact;
  if (foot_frames) s.contact_fraction = double(contact) / foot_frames;
  return s;
}

StabilityTracker::StabilityTracker(const StabilityLimits& limits, int joints, double fps)
    : limits_(limits), joints_(joints), fps_(fps) {
  if (joints < 1 || !(fps > 0) || limits.tail_frames < 1)
    throw InvalidArgument("StabilityTracker: joints, fps and tail_frames must be positive");
}

void StabilityTracker::add(const float* pose) {
  const int t = r_.frames++;
  bool finite = true;
  for (int i = 0; i < joints_ * 3; ++i) finite = finite && std::isfinite(pose[i]);
  if (!finite) {
    if (!r_.non_finite) r_.first_non_finite = t;
    r_.non_finite = true;
    return;  // a NaN pose says nothing about speed or extent
  }
  double extent = 0;
  for (int j = 1; j < joints_; ++j) extent = std::max(extent, norm3(pose + j * 3, pose));
  r_.max_extent = std::max(r_.max_extent, extent);
  if (!r_.exploded && extent > limits_.explode_factor * limits_.real_max_extent) {
    r_.exploded = true;
    r_.first_explosion = t;
  }
  if (!last_.empty()) {
    double speed = 0;
    for (int j = 0; j < joints_; ++j) speed += norm3(pose + j * 3, last_.data() + j * 3);
    tail_speeds_.push_back(speed / joints_ * fps_);
    if (static_cast<int>(tail_speeds_.size()) > limits_.tail_frames) tail_speeds_.pop_front();
  }
  last_.assign(pose, pose + joints_ * 3);
}

StabilityTracker::Result StabilityTracker::result() const {
  Result r = r_;
  if (!tail_speeds_.empty()) {
    for (double s : tail_speeds_) r.tail_speed += s;
    r.tail_speed /= tail_speeds_.size();
  }
  r.frozen = !tail_speeds_.empty() && r.tail_speed < limits_.frozen_ratio * limits_.real_mean_speed;
  return r;
}

}  // namespace motion::eval
