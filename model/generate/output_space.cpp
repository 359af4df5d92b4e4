#include "model/generate/output_space.h"

#include <cmath>
#include <string>

#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"

namespace motion {
namespace {

Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 scaled(const Vec3& v, double s) { return {v[0] * s, v[1] * s, v[2] * s}; }
Vec3 plus(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }

// A vector perpendicular to `up` turned by `radians` about it (right-handed).
Vec3 turned(const Vec3& v, const Vec3& up, double radians) {
  return plus(scaled(v, std::cos(radians)), scaled(cross(up, v), std::sin(radians)));
}

bool is_identity(const Mat3& m) { return m == identity(); }

// The joint's rotation channel values (degrees, channel order) <-> radians in `axes` order.
Vec3 rotation_radians(const Joint& joint, const double* v) {
  Vec3 r{};
  int n = 0;
  for (size_t c = 0; c < joint.channels.size(); ++c)
    if (is_rotation(joint.channels[c]) && n < 3) r[n++] = v[c] * kDegToRad;
  return r;
}
void set_rotation_degrees(const Joint& joint, const Vec3& radians, double* v) {
  int n = 0;
  for (size_t c = 0; c < joint.channels.size(); ++c)
    if (is_rotation(joint.channels[c]) && n < 3) v[c] = radians[n++] / kDegToRad;
}
int position_channels(const Joint& joint) {
  int n = 0;
  for (Channel c : joint.channels) n += is_rotation(c) ? 0 : 1;
  return n;
}

// Axis changes re-express every joint's rotation in its own channel order, so each joint that
// rotates needs three rotation channels about distinct axes (the in-place root too), and one
// that translates, under other axes or units, all three position channels (a partial
// translation would mix with a rotated or scaled offset).
void check_rewritable(const Skeleton& sk, bool rotates, bool scales, bool in_place) {
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const Joint& joint = sk.joints[j];
    std::array<int, 3> axes;
    const bool has_rotation = position_channels(joint) < static_cast<int>(joint.channels.size());
    if ((rotates && has_rotation) || (in_place && j == 0))
      if (!euler_axes(joint, axes))
        throw InvalidArgument("joint " + joint.name +
                              " has no three rotation channels about distinct axes, which other "
                              "output axes or in-place root motion need");
    const int p = position_channels(joint);
    if (p != 0 && p != 3 && (rotates || scales))
      throw InvalidArgument("joint " + joint.name + " has " + std::to_string(p) +
                            " position channels; other output axes or units need 0 or 3");
  }
}

std::optional<Retarget> retarget_for(const Skeleton& model, const RigSpec& rig) {
  if (rig.empty()) return std::nullopt;
  return std::optional<Retarget>(std::in_place, model, parse_rig(rig), rig.joint_map);
}

}  // namespace

Vec3 axis_vector(AxisDir axis) {
  Vec3 v{};
  const int i = static_cast<int>(axis);
  v[i / 2] = i % 2 == 0 ? 1 : -1;
  return v;
}

Mat3 output_basis(AxisDir up, AxisDir facing) {
  const Vec3 u = axis_vector(up), f = axis_vector(facing);
  if (u[0] * f[0] + u[1] * f[1] + u[2] * f[2] != 0)
    throw InvalidArgument("facing_axis: must be perpendicular to up_axis");
  // Columns: where the model's x, y (up) and z (facing) go; x = y cross z keeps it a rotation.
  const Vec3 x = cross(u, f);
  return {x[0], u[0], f[0], x[1], u[1], f[1], x[2], u[2], f[2]};
}

double root_heading(const Mat3& r) { return std::atan2(r[2], r[8]); }

RootMotion compose(const RootMotion& a, const RootMotion& b, const Vec3& up) {
  RootMotion out;
  out.dt = a.dt + b.dt;
  if (out.dt <= 0) return b;
  const double turn_a = a.turn_rate * a.dt;
  // b's velocity is in the character's frame after a's turn.
  const Vec3 d = plus(scaled(a.velocity, a.dt), turned(scaled(b.velocity, b.dt), up, turn_a));
  out.velocity = scaled(d, 1 / out.dt);
  out.turn_rate = (turn_a + b.turn_rate * b.dt) / out.dt;
  return out;
}

std::array<double, 2> model_ground_metres(const OutputSpace& space, OutputFormat format, double model_unit_metres,
                                          const Vec3& point) {
  const double own_unit = format == OutputFormat::kPositions ? 1.0 : model_unit_metres;
  const double unit = space.unit_metres > 0 ? space.unit_metres : own_unit;
  const Vec3 p = motion::apply(transpose(output_basis(space.up, space.facing)), point);
  return {p[0] * unit, p[2] * unit};
}

OutputTransform::OutputTransform(const Skeleton& skeleton, OutputFormat format,
                                 const OutputSpace& space, double fps)
    : retarget_(retarget_for(skeleton, space.rig)), skeleton_(retarget_ ? retarget_->rig() : skeleton),
      format_(format), space_(space), fps_(fps),
      basis_(output_basis(space.up, space.facing)) {
  if (format == OutputFormat::kFeatures && !space.is_default())
    throw InvalidArgument("the features format has no axes, unit, root motion or rig");
  if (skeleton_.joints.empty()) throw InvalidArgument("the skeleton has no joints");
  const double own_unit = format == OutputFormat::kPositions ? 1.0 : skeleton_.unit_metres;
  out_unit_ = space.unit_metres > 0 ? space.unit_metres : own_unit;
  scale_ = skeleton_.unit_metres / out_unit_;
  check_rewritable(skeleton_, !is_identity(basis_), scale_ != 1, space.root == RootMode::kInPlace);
  out_skeleton_ = skeleton_;
  out_skeleton_.unit_metres = out_unit_;
  for (Joint& j : out_skeleton_.joints) {
    j.offset = scaled(motion::apply(basis_, j.offset), scale_);
    j.end_site = scaled(motion::apply(basis_, j.end_site), scale_);
  }
  euler_.assign(skeleton_.joints.size(), Vec3{});
}

void OutputTransform::apply(std::vector<float>& values, bool restart, RootMotion& motion) {
  channels_.assign(values.begin(), values.end());
  if (retarget_) {
    retarget_->apply(channels_.data(), rig_channels_);
    channels_.swap(rig_channels_);
  }
  if (space_.root == RootMode::kInPlace) in_place(channels_, restart, motion);
  if (format_ == OutputFormat::kPositions) {
    write_positions(channels_, values);
    return;
  }
  to_output_axes(channels_);
  values.assign(channels_.begin(), channels_.end());
}

// In the model's space: the root's heading and ground position come out of the pose, and
// their change since the frame before becomes the frame's root motion, in output axes.
void OutputTransform::in_place(std::vector<double>& ch, bool restart, RootMotion& motion) {
  const Joint& root = skeleton_.joints[0];
  double* v = ch.data() + skeleton_.channel_offset(0);
  const Mat3 r = joint_rotation(root, v);
  const Vec3 t = joint_translation(root, v);
  const double h = started_ ? unwrap(root_heading(r), heading_) : root_heading(r);
  const Vec3 ground{t[0], 0, t[2]};
  motion = RootMotion{};
  if (started_ && !restart) {
    const Vec3 d{ground[0] - ground_[0], 0, ground[2] - ground_[2]};
    const Vec3 local = motion::apply(axis_rotation(1, -heading_), d);
    motion.velocity = scaled(motion::apply(basis_, local), scale_ * fps_);
    motion.turn_rate = (h - heading_) * fps_;
    motion.dt = 1 / fps_;
  }
  started_ = true;
  heading_ = h;
  ground_ = ground;
  std::array<int, 3> axes;
  euler_axes(root, axes);
  const Mat3 facing_forward = mul(axis_rotation(1, -h), r);
  root_euler_ = matrix_to_euler(axes, facing_forward, root_euler_);
  set_rotation_degrees(root, root_euler_, v);
  for (size_t c = 0; c < root.channels.size(); ++c)
    if (root.channels[c] == Channel::kXposition || root.channels[c] == Channel::kZposition) v[c] = 0;
}

// A change of basis B of the whole skeleton: offsets and translations B t (scaled), every
// joint's rotation B R B^T, so world positions become B p while the rest pose stands up in the
// output's axes.
void OutputTransform::to_output_axes(std::vector<double>& ch) {
  const bool rotate = !is_identity(basis_);
  if (!rotate && scale_ == 1) return;
  const Mat3 bt = transpose(basis_);
  double* v = ch.data();
  for (size_t j = 0; j < skeleton_.joints.size(); ++j) {
    const Joint& joint = skeleton_.joints[j];
    if (position_channels(joint) == 3) {
      const Vec3 t = scaled(motion::apply(basis_, joint_translation(joint, v)), scale_);
      for (size_t c = 0; c < joint.channels.size(); ++c)
        if (!is_rotation(joint.channels[c])) v[c] = t[channel_axis(joint.channels[c])];
    }
    std::array<int, 3> axes;
    if (rotate && euler_axes(joint, axes)) {
      const Mat3 r = euler_to_matrix(axes, rotation_radians(joint, v));
      euler_[j] = matrix_to_euler(axes, mul(mul(basis_, r), bt), euler_[j]);
      set_rotation_degrees(joint, euler_[j], v);
    }
    v += joint.channels.size();
  }
}

void OutputTransform::write_positions(const std::vector<double>& ch, std::vector<float>& values) {
  forward_kinematics(skeleton_, ch.data(), rot_, pos_);
  values.resize(3 * pos_.size());
  for (size_t j = 0; j < pos_.size(); ++j) {
    const Vec3 p = scaled(motion::apply(basis_, pos_[j]), scale_);
    for (int a = 0; a < 3; ++a) values[3 * j + a] = static_cast<float>(p[a]);
  }
}

}  // namespace motion
