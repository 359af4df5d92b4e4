// Pose features (docs/MODEL.md, "Pose as a signal over joints") and their inverse.
#include "model/data/features.h"

#include <cmath>

#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/data/rotation.h"

namespace motion {
namespace {

// Heading (yaw about y) of a root rotation: the direction its local z axis faces on the ground.
double heading_of(const Mat3& r) { return std::atan2(r[2], r[8]); }

std::vector<int> rotation_channels(const Joint& j) {
  std::vector<int> idx;
  for (size_t c = 0; c < j.channels.size(); ++c)
    if (is_rotation(j.channels[c])) idx.push_back(static_cast<int>(c));
  return idx;
}

constexpr const char* k6dNames[6] = {"r00", "r10", "r20", "r01", "r11", "r21"};

void append_6d(const Mat3& r, std::vector<double>& x) {
  for (int col = 0; col < 2; ++col)
    for (int row = 0; row < 3; ++row) x.push_back(r[row * 3 + col]);
}

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Gram-Schmidt on the two stored columns; the third is their cross product. A zero column (never
// in data, possible in a model's output) is replaced by a unit axis so the result stays a rotation.
Mat3 matrix_from_6d(const float* v) {
  Vec3 a{v[0], v[1], v[2]}, b{v[3], v[4], v[5]};
  auto normalise = [](Vec3& u) {
    const double n = std::sqrt(dot(u, u));
    if (n < 1e-9) return false;
    for (double& c : u) c /= n;
    return true;
  };
  if (!normalise(a)) a = {1, 0, 0};
  auto orthogonalise = [&](Vec3& u) {
    const double d = dot(a, u);
    for (int n = 0; n < 3; ++n) u[n] -= d * a[n];
    return normalise(u);
  };
  if (!orthogonalise(b)) {
    int smallest = 0;  // the axis least aligned with a
    for (int n = 1; n < 3; ++n)
      if (std::abs(a[n]) < std::abs(a[smallest])) smallest = n;
    b = {0, 0, 0};
    b[smallest] = 1;
    orthogonalise(b);
  }
  const Vec3 c{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  return {a[0], b[0], c[0], a[1], b[1], c[1], a[2], b[2], c[2]};
}

void check_layout(const FeatureLayout& layout, const Skeleton& sk) {
  if (!same_layout(layout.skeleton, sk))
    throw InvalidArgument("motion skeleton does not match the feature layout (joints or channels differ)");
}

}  // namespace

RotationFormat parse_rotation_format(const std::string& name) {
  if (name == "euler") return RotationFormat::kEuler;
  if (name == "6d") return RotationFormat::k6d;
  throw InvalidArgument("rotation format '" + name + "' is not euler or 6d");
}

bool euler_axes(const Joint& joint, std::array<int, 3>& axes) {
  int n = 0;  // counted without a vector: from_features calls this per frame
  for (Channel c : joint.channels)
    if (is_rotation(c) && n++ < 3) axes[n - 1] = channel_axis(c);
  if (n != 3) return false;
  return axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2];
}

FeatureLayout FeatureLayout::for_skeleton(const Skeleton& skeleton, RotationFormat rotation) {
  if (skeleton.joints.empty()) throw InvalidArgument("feature layout: skeleton has no joints");
  const Joint& root = skeleton.joints[0];
  std::array<int, 3> axes;
  if (!euler_axes(root, axes))
    throw InvalidArgument("feature layout: root joint " + root.name + " needs three rotation channels about distinct axes");
  FeatureLayout l;
  l.skeleton = skeleton;
  l.rotation = rotation;
  l.six_d_axes.resize(skeleton.joints.size());
  auto add = [&](const std::string& name, int joint) {
    l.names.push_back(name);
    l.joint_of.push_back(joint);
  };
  add(root.name + ".height", 0);
  for (int c : rotation_channels(root)) add(root.name + "." + channel_name(root.channels[c]), 0);
  add(root.name + ".heading_change", 0);
  add(root.name + ".dx", 0);
  add(root.name + ".dz", 0);
  for (size_t j = 1; j < skeleton.joints.size(); ++j) {
    const Joint& joint = skeleton.joints[j];
    std::array<int, 3> joint_axes;
    if (rotation == RotationFormat::k6d && euler_axes(joint, joint_axes)) {
      l.six_d_axes[j] = joint_axes;
      for (const char* n : k6dNames) add(joint.name + "." + n, static_cast<int>(j));
      continue;
    }
    for (int c : rotation_channels(joint)) add(joint.name + "." + channel_name(joint.channels[c]), static_cast<int>(j));
  }
  return l;
}

FeatureClip to_features(const FeatureLayout& layout, const Motion& motion) {
  check_layout(layout, motion.skeleton);
  const Skeleton& sk = motion.skeleton;
  const Joint& root = sk.joints[0];
  std::array<int, 3> axes;
  euler_axes(root, axes);
  FeatureClip clip;
  clip.dim = layout.dim();
  clip.frames = motion.frames;
  clip.values.resize(static_cast<size_t>(clip.dim) * motion.frames);
  std::vector<double> prev(clip.dim, 0.0);
  double prev_heading = 0;
  Vec3 prev_pos{};
  Vec3 prev_euler{};
  for (int f = 0; f < motion.frames; ++f) {
    const double* v = motion.frame(f);
    const Mat3 r = joint_rotation(root, v);
    const Vec3 p = joint_translation(root, v);
    const double h = heading_of(r);
    std::vector<double> x;
    x.reserve(clip.dim);
    x.push_back(p[1]);
    const Vec3 e = matrix_to_euler(axes, mul(axis_rotation(1, -h), r), prev_euler);
    prev_euler = e;
    x.insert(x.end(), e.begin(), e.end());
    if (f == 0) {
      x.insert(x.end(), {0.0, 0.0, 0.0});
    } else {
      const double dx = p[0] - prev_pos[0], dz = p[2] - prev_pos[2];
      const double c = std::cos(prev_heading), s = std::sin(prev_heading);
      x.push_back(unwrap(h - prev_heading, 0));
      x.push_back(c * dx - s * dz);
      x.push_back(s * dx + c * dz);
    }
    prev_heading = h;
    prev_pos = p;
    v += root.channels.size();
    for (size_t j = 1; j < sk.joints.size(); ++j) {
      const Joint& joint = sk.joints[j];
      if (layout.six_d_axes[j]) {
        append_6d(joint_rotation(joint, v), x);
        v += joint.channels.size();
        continue;
      }
      for (size_t c = 0; c < joint.channels.size(); ++c) {
        if (!is_rotation(joint.channels[c])) continue;
        const double a = v[c] * kDegToRad;
        x.push_back(f == 0 ? a : unwrap(a, prev[x.size()]));
      }
      v += joint.channels.size();
    }
    float* out = clip.values.data() + static_cast<size_t>(f) * clip.dim;
    for (int d = 0; d < clip.dim; ++d) out[d] = static_cast<float>(x[d]);
    prev = x;
  }
  // Frame 0 has no predecessor: give it frame 1's motion so no clip starts with a false standstill.
  if (clip.frames >= 2)
    for (int d = FeatureLayout::kHeadingChange; d < FeatureLayout::kJointsBegin; ++d) clip.values[d] = clip.values[clip.dim + d];
  return clip;
}

void frame_channels(const FeatureLayout& layout, const float* x, double heading, double px, double pz,
                    std::vector<Vec3>& euler, double* v) {
  const Skeleton& sk = layout.skeleton;
  const Joint& root = sk.joints[0];
  std::array<int, 3> axes;
  euler_axes(root, axes);
  const Mat3 r = mul(axis_rotation(1, heading), euler_to_matrix(axes, {x[1], x[2], x[3]}));
  euler[0] = matrix_to_euler(axes, r, euler[0]);
  int rot = 0;
  for (size_t ch = 0; ch < root.channels.size(); ++ch) {
    switch (root.channels[ch]) {
      case Channel::kXposition: v[ch] = px; break;
      case Channel::kYposition: v[ch] = x[0]; break;
      case Channel::kZposition: v[ch] = pz; break;
      default: v[ch] = euler[0][rot++] / kDegToRad;
    }
  }
  v += root.channels.size();
  // The 6-D joints' Euler angles all at once (their atan2 and asin in vectors), in buffers of the
  // calling thread: nothing allocated per frame.
  thread_local std::vector<std::array<int, 3>> axes_of;
  thread_local std::vector<Mat3> rotations;
  thread_local std::vector<Vec3> angles;
  axes_of.clear(), rotations.clear(), angles.clear();
  for (size_t j = 1, d = FeatureLayout::kJointsBegin; j < sk.joints.size(); ++j) {
    if (const auto& joint_axes = layout.six_d_axes[j]) {
      axes_of.push_back(*joint_axes);
      rotations.push_back(matrix_from_6d(x + d));
      angles.push_back(euler[j]);
      d += 6;
    } else {
      for (Channel c : sk.joints[j].channels) d += is_rotation(c) ? 1 : 0;  // its angles, as they are
    }
  }
  matrices_to_euler(axes_of.data(), rotations.data(), angles.data(), static_cast<int>(angles.size()));
  int d = FeatureLayout::kJointsBegin;
  for (size_t j = 1, six_d = 0; j < sk.joints.size(); ++j) {
    const Joint& joint = sk.joints[j];
    if (layout.six_d_axes[j]) {
      euler[j] = angles[six_d++];
      d += 6;
      int rot = 0;
      for (size_t ch = 0; ch < joint.channels.size(); ++ch)
        v[ch] = is_rotation(joint.channels[ch]) ? euler[j][rot++] / kDegToRad
                                                : joint.offset[channel_axis(joint.channels[ch])];
      v += joint.channels.size();
      continue;
    }
    for (size_t ch = 0; ch < joint.channels.size(); ++ch)
      v[ch] = is_rotation(joint.channels[ch]) ? x[d++] / kDegToRad : joint.offset[channel_axis(joint.channels[ch])];
    v += joint.channels.size();
  }
}

Motion from_features(const FeatureLayout& layout, const FeatureClip& clip, double frame_time, double start_heading,
                     double start_x, double start_z) {
  if (clip.dim != layout.dim())
    throw InvalidArgument("feature clip has " + std::to_string(clip.dim) + " channels, the layout " +
                          std::to_string(layout.dim()));
  if (clip.values.size() != static_cast<size_t>(clip.dim) * clip.frames)
    throw InvalidArgument("feature clip holds " + std::to_string(clip.values.size()) + " values, not frames x dim");
  if (!(frame_time > 0)) throw InvalidArgument("frame time must be positive");
  Motion m;
  m.skeleton = layout.skeleton;
  m.frame_time = frame_time;
  m.frames = clip.frames;
  const Skeleton& sk = m.skeleton;
  const int channels = sk.channel_count();
  m.values.assign(static_cast<size_t>(channels) * clip.frames, 0.0);
  double h = start_heading, px = start_x, pz = start_z;
  std::vector<Vec3> euler(sk.joints.size(), Vec3{});
  for (int f = 0; f < clip.frames; ++f) {
    const float* x = clip.frame(f);
    if (f > 0) {  // frame 0 stands at the start; its heading change and displacement are frame 1's
      const double c = std::cos(h), s = std::sin(h);
      px += c * x[5] + s * x[6];
      pz += -s * x[5] + c * x[6];
      h += x[4];
    }
    frame_channels(layout, x, h, px, pz, euler, m.frame(f));
  }
  return m;
}

}  // namespace motion
