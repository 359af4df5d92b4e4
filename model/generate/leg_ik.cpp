#include "model/generate/leg_ik.h"

#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/vec3.h"

namespace motion {

using namespace vec;

LegChain leg_chain(const Skeleton& sk, int ankle, const std::string& what) {
  LegChain leg;
  leg.ankle = ankle;
  leg.knee = sk.joints[ankle].parent;
  leg.hip = leg.knee >= 0 ? sk.joints[leg.knee].parent : -1;
  if (leg.hip < 0) throw InvalidArgument(what + ": ankle " + sk.joints[ankle].name + " has no knee and hip above it");
  const int joints[3] = {leg.hip, leg.knee, leg.ankle};
  for (int i = 0; i < 3; ++i) {
    const Joint& joint = sk.joints[joints[i]];
    if (!euler_axes(joint, leg.axes[i]))
      throw InvalidArgument(what + ": joint " + joint.name + " needs three rotation channels about distinct axes");
    int first = 0;
    while (!is_rotation(joint.channels[first])) ++first;
    leg.rotation_channel[i] = sk.channel_offset(joints[i]) + first;
  }
  return leg;
}

void solve_leg(const Skeleton& sk, const LegChain& leg, const Vec3& target, std::vector<double>& channels,
               const std::vector<Mat3>& rot, const std::vector<Vec3>& pos) {
  const Vec3 a = pos[leg.hip], b = pos[leg.knee], c = pos[leg.ankle];
  const double lab = length(sub(b, a)), lcb = length(sub(c, b));
  const double lat = std::clamp(length(sub(target, a)), 1e-6, (lab + lcb) * (1 - 1e-6));
  Vec3 axis = cross(sub(c, a), sub(b, a));
  if (length(axis) < 1e-9 * lab * lcb) axis = motion::apply(rot[leg.hip], {1, 0, 0});  // a straight leg bends about x
  axis = unit(axis);
  const double hip0 = angle_between(sub(c, a), sub(b, a)), knee0 = angle_between(sub(a, b), sub(c, b));
  const double hip1 = std::acos(std::clamp((lcb * lcb - lab * lab - lat * lat) / (-2 * lab * lat), -1.0, 1.0));
  const double knee1 = std::acos(std::clamp((lat * lat - lab * lab - lcb * lcb) / (-2 * lab * lcb), -1.0, 1.0));
  const Mat3 r0 = axis_angle(axis, hip1 - hip0), r1 = axis_angle(axis, knee1 - knee0);
  const Vec3 b1 = add(a, motion::apply(r0, sub(b, a))), c1 = add(a, motion::apply(r0, sub(c, a)));
  const Vec3 c2 = add(b1, motion::apply(r1, sub(c1, b1)));
  const Mat3 r2 = rotation_between(sub(c2, a), sub(target, a));
  const Mat3 hip_world = mul(r2, mul(r0, rot[leg.hip]));
  const Mat3 knee_world = mul(r2, mul(r1, mul(r0, rot[leg.knee])));
  const int parent = sk.joints[leg.hip].parent;
  const Mat3 locals[3] = {parent >= 0 ? mul(transpose(rot[parent]), hip_world) : hip_world,
                          mul(transpose(hip_world), knee_world), mul(transpose(knee_world), rot[leg.ankle])};
  for (int i = 0; i < 3; ++i) {
    double* v = channels.data() + leg.rotation_channel[i];
    const Vec3 near{v[0] * kDegToRad, v[1] * kDegToRad, v[2] * kDegToRad};
    const Vec3 e = matrix_to_euler(leg.axes[i], locals[i], near);
    for (int k = 0; k < 3; ++k) v[k] = e[k] / kDegToRad;
  }
}

}  // namespace motion
