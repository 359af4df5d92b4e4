// Folding a rig whose joints carry their translation in position channels (bvh.h) into the
// standard shape: one moving root, fixed OFFSETs below it.
#include <cmath>
#include <cstdio>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"

namespace motion {
namespace {

std::string metres(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g m", m);
  return buf;
}

bool has_rotation(const Joint& j, const double* v) {
  for (size_t c = 0; c < j.channels.size(); ++c)
    if (is_rotation(j.channels[c]) && v[c] != 0) return true;
  return false;
}

}  // namespace

Motion fold_translation_channels(const Motion& raw, const std::string& name, double tolerance_metres) {
  const Skeleton& in = raw.skeleton;
  if (in.joints.size() < 2) throw ParseError(name + ": the root has no joint below it to become the root");
  int children = 0;
  for (const Joint& j : in.joints) children += j.parent == 0;
  const Joint &top = in.joints[0], &body = in.joints[1];
  if (children != 1 || top.has_end_site)
    throw ParseError(name + ": root " + top.name + " has " + std::to_string(children) + " joints" +
                     (top.has_end_site ? " and an End Site" : "") + " below it; folding it into " + body.name +
                     " needs exactly one joint");
  if (raw.frames < 1) throw ParseError(name + ": no frames to read the joints' translations from");

  Motion out;
  out.frame_time = raw.frame_time;
  out.frames = raw.frames;
  Skeleton& sk = out.skeleton;
  sk.unit_metres = in.unit_metres;
  std::vector<int> first(in.joints.size());  // each source joint's first channel in a frame
  for (size_t j = 0; j < in.joints.size(); ++j) first[j] = in.channel_offset(static_cast<int>(j));
  std::vector<std::vector<int>> source(in.joints.size() - 1);  // per new joint: its rotation channels in the source
  for (size_t j = 1; j < in.joints.size(); ++j) {
    Joint k = in.joints[j];
    --k.parent;
    k.channels.clear();
    if (j == 1) {  // the root's translation is all channels, its OFFSET 0: readers that add them agree
      k.offset = {0, 0, 0};
      k.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    } else {
      k.offset = joint_translation(in.joints[j], raw.frame(0) + first[j]);
    }
    for (size_t c = 0; c < in.joints[j].channels.size(); ++c)
      if (is_rotation(in.joints[j].channels[c])) {
        k.channels.push_back(in.joints[j].channels[c]);
        source[j - 1].push_back(static_cast<int>(c));
      }
    sk.joints.push_back(std::move(k));
  }
  std::array<int, 3> body_axes{};
  const bool body_euler = euler_axes(body, body_axes);

  const double tolerance = tolerance_metres / in.unit_metres;
  out.values.resize(static_cast<size_t>(out.frames) * sk.channel_count());
  for (int f = 0; f < raw.frames; ++f) {
    const double* v = raw.frame(f);
    double* o = out.frame(f);
    // The root: the old root's transform composed with the body's.
    const double* vb = v + first[1];
    const Vec3 tt = joint_translation(top, v), tb = joint_translation(body, vb);
    const Mat3 rt = joint_rotation(top, v);
    const Vec3 d = apply(rt, tb);
    for (int a = 0; a < 3; ++a) *o++ = tt[a] + d[a];
    if (!has_rotation(top, v)) {  // the usual case: the body's own angles, bit for bit
      for (int c : source[0]) *o++ = vb[c];
    } else {
      if (!body_euler)
        throw ParseError(name + ": root " + top.name + " rotates at frame " + std::to_string(f + 1) + " but " +
                         body.name + " has no three rotation channels to take its rotation");
      Vec3 own;  // the body's own angles: the composed ones are taken nearest to them
      for (int a = 0; a < 3; ++a) own[a] = vb[source[0][a]] * kDegToRad;
      for (double a : matrix_to_euler(body_axes, mul(rt, joint_rotation(body, vb)), own)) *o++ = a / kDegToRad;
    }
    // Every other joint: its rotation channels; its translation must be the OFFSET taken from frame 1.
    for (size_t j = 2; j < in.joints.size(); ++j) {
      const Joint& joint = in.joints[j];
      const double* vj = v + first[j];
      const Vec3 t = joint_translation(joint, vj), &offset = sk.joints[j - 1].offset;
      const double moved = std::hypot(t[0] - offset[0], t[1] - offset[1], t[2] - offset[2]);
      if (moved > tolerance)
        throw ParseError(name + ": joint " + joint.name + "'s translation at frame " + std::to_string(f + 1) + " is " +
                         metres(moved * in.unit_metres) + " from frame 1's (tolerance " + metres(tolerance_metres) +
                         "): its position channels hold motion, not a bone, and folding them into its OFFSET would lose it");
      for (int c : source[j - 1]) *o++ = vj[c];
    }
  }
  return out;
}

}  // namespace motion
