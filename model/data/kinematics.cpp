#include "model/data/kinematics.h"

#include "model/data/rotation.h"

namespace motion {

Mat3 joint_rotation(const Joint& joint, const double* channel_values) {
  Mat3 r = identity();
  bool any = false;
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    if (!is_rotation(joint.channels[c])) continue;
    const Mat3 a = axis_rotation(channel_axis(joint.channels[c]), channel_values[c] * kDegToRad);
    r = any ? mul(r, a) : a;
    any = true;
  }
  return r;
}

Vec3 joint_translation(const Joint& joint, const double* channel_values) {
  Vec3 t = joint.offset;
  for (size_t c = 0; c < joint.channels.size(); ++c)
    if (!is_rotation(joint.channels[c])) t[channel_axis(joint.channels[c])] = channel_values[c];
  return t;
}

void forward_kinematics(const Skeleton& sk, const double* v, std::vector<Mat3>& rot, std::vector<Vec3>& pos) {
  static const std::vector<char> all;
  forward_kinematics(sk, v, all, rot, pos);
}

// `needed` empty: every joint.
void forward_kinematics(const Skeleton& sk, const double* v, const std::vector<char>& needed,
                        std::vector<Mat3>& rot, std::vector<Vec3>& pos) {
  const size_t n = sk.joints.size();
  rot.resize(n);
  pos.resize(n);
  for (size_t j = 0; j < n; ++j) {
    const Joint& joint = sk.joints[j];
    if (!needed.empty() && !needed[j]) {
      v += joint.channels.size();
      continue;
    }
    const Mat3 local = joint_rotation(joint, v);
    const Vec3 t = joint_translation(joint, v);
    v += joint.channels.size();
    if (joint.parent < 0) {
      rot[j] = local;
      pos[j] = t;
    } else {
      rot[j] = mul(rot[joint.parent], local);
      const Vec3 d = apply(rot[joint.parent], t);
      pos[j] = {pos[joint.parent][0] + d[0], pos[joint.parent][1] + d[1], pos[joint.parent][2] + d[2]};
    }
  }
}

std::vector<double> joint_positions(const Skeleton& skeleton, const double* frame_values) {
  std::vector<Mat3> rot;
  std::vector<Vec3> pos;
  forward_kinematics(skeleton, frame_values, rot, pos);
  std::vector<double> out;
  out.reserve(pos.size() * 3);
  for (const Vec3& p : pos)
    for (double c : p) out.push_back(c * skeleton.unit_metres);
  return out;
}

std::vector<double> joint_positions(const Motion& motion) {
  std::vector<double> out;
  out.reserve(static_cast<size_t>(motion.frames) * motion.skeleton.joints.size() * 3);
  std::vector<Mat3> rot;
  std::vector<Vec3> pos;
  for (int f = 0; f < motion.frames; ++f) {
    forward_kinematics(motion.skeleton, motion.frame(f), rot, pos);
    for (const Vec3& p : pos)
      for (double c : p) out.push_back(c * motion.skeleton.unit_metres);
  }
  return out;
}

}  // namespace motion
