#include "model/generate/foot_lock.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/generate/motion_filters.h"

namespace motion {
namespace {

// A contact ends when its toe is this much higher or faster than the thresholds that start one,
// so a foot near both does not lock and let go frame after frame.
constexpr double kRelease = 1.5;
// A lock lets go when the animated toe is this far (metres) from it: the body has walked on.
constexpr double kUnlockRadiusM = 0.2;
// How fast the lowest toe height the body is lowered by creeps up between steps (m/s): slow
// enough to hold over a step (0.3-0.5 s), so only a float that lasts a whole step is taken out.
constexpr double kLowestRise = 0.01;
// Time constant (s) of the body's drop following that height, so lowering never jumps.
constexpr double kDropSeconds = 1.0;

Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double length(const Vec3& a) { return std::sqrt(dot(a, a)); }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 unit(const Vec3& a) {
  const double n = length(a);
  return n > 0 ? scale(a, 1 / n) : a;
}
double angle_between(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(dot(unit(a), unit(b)), -1.0, 1.0));
}
Mat3 axis_angle(const Vec3& axis, double radians) {  // Rodrigues; axis of unit length
  const double c = std::cos(radians), s = std::sin(radians), t = 1 - c;
  const double x = axis[0], y = axis[1], z = axis[2];
  return {t * x * x + c,     t * x * y - s * z, t * x * z + s * y,
          t * x * y + s * z, t * y * y + c,     t * y * z - s * x,
          t * x * z - s * y, t * y * z + s * x, t * z * z + c};
}
// The rotation taking direction a onto direction b by the shortest arc.
Mat3 rotation_between(const Vec3& a, const Vec3& b) {
  const Vec3 axis = cross(a, b);
  const double n = length(axis);
  if (n < 1e-12) return identity();
  return axis_angle(scale(axis, 1 / n), angle_between(a, b));
}

// Inertialization (Bollo; Holden's spring-damper form): an offset that decays to zero with a
// critically damped spring of the given halflife, continuous in position and velocity.
void decay_offset(Vec3& x, Vec3& v, double halflife, double dt) {
  const double y = 4 * std::log(2.0) / halflife / 2;
  const double e = std::exp(-y * dt);
  for (int c = 0; c < 3; ++c) {
    const double j = v[c] + x[c] * y;
    x[c] = e * (x[c] + j * dt);
    v[c] = e * (v[c] - j * y * dt);
  }
}

int find_ankle(const Skeleton& sk, int side) {
  static const char* names[2][4] = {{"LeftFoot", "lFoot", "lfoot", "Foot_L"}, {"RightFoot", "rFoot", "rfoot", "Foot_R"}};
  for (const char* n : names[side])
    if (int j = sk.find(n); j >= 0) return j;
  throw InvalidArgument(fmt::format("the skeleton has no {} foot joint (looked for {})", side ? "right" : "left",
                                    fmt::join(names[side], ", ")));
}

}  // namespace

void to_json(nlohmann::json& j, const FootGround& g) {
  j = {{"points", g.points}, {"height", g.height}};
}

void from_json(const nlohmann::json& j, FootGround& g) {
  j.at("points").get_to(g.points);
  j.at("height").get_to(g.height);
  for (int side = 0; side < 2; ++side)
    if (g.points[side].size() != g.height[side].size())
      throw InvalidArgument(fmt::format("foot_ground: {} points and {} heights", g.points[side].size(), g.height[side].size()));
}

std::array<std::vector<FootPoint>, 2> foot_points(const Skeleton& sk) {
  std::array<std::vector<FootPoint>, 2> feet;
  for (int side = 0; side < 2; ++side) {
    const int ankle = find_ankle(sk, side);
    std::vector<FootPoint>& f = feet[side];
    f.push_back({ankle, false});
    if (sk.joints[ankle].has_end_site) f.push_back({ankle, true});
    for (size_t j = 0; j < sk.joints.size(); ++j)
      if (sk.joints[j].parent == ankle) {
        f.push_back({static_cast<int>(j), false});
        if (sk.joints[j].has_end_site) f.push_back({static_cast<int>(j), true});
      }
  }
  return feet;
}

std::string point_name(const Skeleton& sk, const FootPoint& p) { return sk.joints[p.joint].name + (p.end ? ".end" : ""); }

namespace {
Vec3 point_position(const Skeleton& sk, const FootPoint& p, const std::vector<Mat3>& rot, const std::vector<Vec3>& pos) {
  return p.end ? add(pos[p.joint], apply(rot[p.joint], sk.joints[p.joint].end_site)) : pos[p.joint];
}
}  // namespace

std::optional<FootGround> estimate_foot_ground(const Skeleton& model, const std::vector<Motion>& trials, int up_axis) {
  std::array<std::vector<FootPoint>, 2> feet;
  try {
    feet = foot_points(model);
  } catch (const InvalidArgument&) {
    return std::nullopt;
  }
  std::array<std::vector<std::vector<double>>, 2> heights;
  for (int side = 0; side < 2; ++side) heights[side].resize(feet[side].size());
  std::vector<Mat3> rot;
  std::vector<Vec3> pos;
  for (const Motion& m : trials) {
    const std::array<std::vector<FootPoint>, 2> own = foot_points(m.skeleton);
    for (int side = 0; side < 2; ++side) {
      std::vector<std::string> want, have;
      for (const FootPoint& p : feet[side]) want.push_back(point_name(model, p));
      for (const FootPoint& p : own[side]) have.push_back(point_name(m.skeleton, p));
      if (want != have)
        throw InvalidArgument(fmt::format("foot ground: a trial's foot has points {}, the model's {}", fmt::join(have, ", "),
                                          fmt::join(want, ", ")));
    }
    for (int f = 0; f < m.frames; ++f) {
      forward_kinematics(m.skeleton, m.frame(f), rot, pos);
      for (int side = 0; side < 2; ++side)
        for (size_t p = 0; p < own[side].size(); ++p)
          heights[side][p].push_back(point_position(m.skeleton, own[side][p], rot, pos)[up_axis] * m.skeleton.unit_metres /
                                     model.unit_metres);
    }
  }
  const Skeleton& sk = model;
  FootGround g;
  for (int side = 0; side < 2; ++side)
    for (size_t p = 0; p < feet[side].size(); ++p) {
      std::vector<double>& h = heights[side][p];
      if (h.empty()) throw InvalidArgument("foot ground: no training frames to find the ground from");
      const size_t k = static_cast<size_t>(0.05 * (h.size() - 1) + 0.5);
      std::nth_element(h.begin(), h.begin() + k, h.end());
      g.points[side].push_back(point_name(sk, feet[side][p]));
      g.height[side].push_back(h[k]);
    }
  return g;
}

FootLock::FootLock(const Skeleton& skeleton, int up_axis, const FootGround& ground, const FilterConfig& config,
                   double fps)
    : skeleton_(skeleton), up_(up_axis), halflife_(config.foot_lock_halflife), dt_(1.0 / fps) {
  const std::array<std::vector<FootPoint>, 2> feet = foot_points(skeleton_);
  const double metres = skeleton_.unit_metres;
  contact_height_ = config.contact_height / metres;
  contact_speed_ = config.contact_speed / metres;
  unlock_radius_ = kUnlockRadiusM / metres;
  const Joint& root = skeleton_.joints[0];
  for (size_t c = 0; c < root.channels.size(); ++c)
    if (!is_rotation(root.channels[c]) && channel_axis(root.channels[c]) == up_) root_height_channel_ = static_cast<int>(c);
  if (root_height_channel_ < 0) throw InvalidArgument("foot lock: the root " + root.name + " has no height channel");
  chain_.assign(skeleton_.joints.size(), 0);
  for (int side = 0; side < 2; ++side) {
    Leg& leg = legs_[side];
    leg.points = feet[side];
    if (leg.points.size() < 2)
      throw InvalidArgument("foot lock: ankle " + skeleton_.joints[feet[side][0].joint].name +
                            " has no toe joint or End Site below it");
    for (const FootPoint& p : leg.points)
      if (leg.toe.joint < 0 && !p.end && p.joint != feet[side][0].joint) leg.toe = p;
    if (leg.toe.joint < 0) leg.toe = feet[side][1];  // no toe joint (daz): the ankle's End Site
    leg.ankle = feet[side][0].joint;
    leg.knee = skeleton_.joints[leg.ankle].parent;
    leg.hip = leg.knee >= 0 ? skeleton_.joints[leg.knee].parent : -1;
    if (leg.hip < 0) throw InvalidArgument("foot lock: ankle " + skeleton_.joints[leg.ankle].name + " has no knee and hip above it");
    std::vector<std::string> names;
    for (const FootPoint& p : leg.points) names.push_back(point_name(skeleton_, p));
    if (ground.points[side] != names)
      throw InvalidArgument(fmt::format("foot lock: the model's foot ground is for points {}, the skeleton's {} foot has {}",
                                        fmt::join(ground.points[side], ", "), side ? "right" : "left", fmt::join(names, ", ")));
    leg.ground = ground.height[side];
    for (const FootPoint& p : leg.points)
      for (int j = p.joint; j >= 0 && !chain_[j]; j = skeleton_.joints[j].parent) chain_[j] = 1;
    const int joints[3] = {leg.hip, leg.knee, leg.ankle};
    for (int i = 0; i < 3; ++i) {
      const Joint& joint = skeleton_.joints[joints[i]];
      if (!euler_axes(joint, leg.axes[i]))
        throw InvalidArgument("foot lock: joint " + joint.name + " needs three rotation channels about distinct axes");
      int first = 0;
      while (!is_rotation(joint.channels[first])) ++first;
      leg.rotation_channel[i] = skeleton_.channel_offset(joints[i]) + first;
    }
  }
}

// Holden's contact_update: the output toe follows the animation, or the lock point while locked,
// through an offset that decays after each switch.
void FootLock::update_contact(const Vec3& toe, double sole, FootContact& foot) const {
  Vec3 input_velocity{};
  if (foot.started) input_velocity = scale(sub(toe, foot.input), 1 / dt_);
  else foot.position = toe;
  foot.input = toe;
  const int a = (up_ + 1) % 3, b = (up_ + 2) % 3;
  const double height = sole, speed = std::hypot(input_velocity[a], input_velocity[b]);
  const bool contact = foot.contact ? height < kRelease * contact_height_ && speed < kRelease * contact_speed_
                                    : foot.started && height < contact_height_ && speed < contact_speed_;
  decay_offset(foot.offset, foot.offset_velocity, halflife_, dt_);
  const Vec3 source = foot.locked ? foot.point : toe;
  const Vec3 source_velocity = foot.locked ? Vec3{} : input_velocity;
  const bool unlock = foot.locked && length(sub(foot.point, toe)) > unlock_radius_;
  const double planted = toe[up_] - sole;  // the toe's height with the sole on the ground
  if (contact && !foot.contact) {  // lock where the output toe is, with the sole on the ground
    foot.locked = true;
    foot.point = add(source, foot.offset);
    foot.point[up_] = planted;
    foot.offset = sub(add(source, foot.offset), foot.point);
    foot.offset_velocity = add(source_velocity, foot.offset_velocity);
  } else if (foot.locked && (!contact || unlock)) {
    foot.locked = false;
    foot.offset = sub(add(source, foot.offset), toe);
    foot.offset_velocity = sub(add(source_velocity, foot.offset_velocity), input_velocity);
  }
  foot.contact = contact;
  foot.started = true;
  foot.position = add(foot.locked ? foot.point : toe, foot.offset);
  foot.position[up_] = std::max(foot.position[up_], planted);  // the sole never below the ground
}

// Two-bone IK (Holden's form): bend hip and knee so the ankle reaches `target`; the ankle keeps
// its world orientation, so the toe lands where the ankle's animated offset puts it.
void FootLock::solve(const Leg& leg, const Vec3& target, std::vector<double>& channels, std::vector<Mat3>& rot,
                     std::vector<Vec3>& pos) const {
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
  const int parent = skeleton_.joints[leg.hip].parent;
  const Mat3 locals[3] = {parent >= 0 ? mul(transpose(rot[parent]), hip_world) : hip_world,
                          mul(transpose(hip_world), knee_world), mul(transpose(knee_world), rot[leg.ankle])};
  for (int i = 0; i < 3; ++i) {
    double* v = channels.data() + leg.rotation_channel[i];
    const Vec3 near{v[0] * kDegToRad, v[1] * kDegToRad, v[2] * kDegToRad};
    const Vec3 e = matrix_to_euler(leg.axes[i], locals[i], near);
    for (int k = 0; k < 3; ++k) v[k] = e[k] / kDegToRad;
  }
}

double FootLock::sole(const Leg& leg, const std::vector<Mat3>& rot, const std::vector<Vec3>& pos) const {
  double h = std::numeric_limits<double>::infinity();
  for (size_t p = 0; p < leg.points.size(); ++p)
    h = std::min(h, point_position(skeleton_, leg.points[p], rot, pos)[up_] - leg.ground[p]);
  return h;
}

void FootLock::ground(FootState& state, std::vector<double>& channels, const std::vector<Mat3>& rot,
                      std::vector<Vec3>& pos) const {
  const double lowest = std::min(sole(legs_[0], rot, pos), sole(legs_[1], rot, pos));
  state.lowest = state.started ? std::min(lowest, state.lowest + kLowestRise / skeleton_.unit_metres * dt_) : lowest;
  state.drop += (1 - std::exp(-dt_ / kDropSeconds)) * (state.lowest - state.drop);
  state.started = true;
  channels[root_height_channel_] -= state.drop;
  for (Vec3& p : pos) p[up_] -= state.drop;
}

void FootLock::apply(std::vector<double>& channels, FootState& state) const {
  thread_local std::vector<Mat3> rot;
  thread_local std::vector<Vec3> pos;
  // The legs' chains only (a fifth of the daz skeleton): nothing else of the pose is read here.
  forward_kinematics(skeleton_, channels.data(), chain_, rot, pos);
  ground(state, channels, rot, pos);
  for (int side = 0; side < 2; ++side) {
    const Leg& leg = legs_[side];
    const Vec3 toe = point_position(skeleton_, leg.toe, rot, pos);
    update_contact(toe, sole(leg, rot, pos), state.feet[side]);
    // The ankle goes where the toe's target puts it with the animated ankle-to-toe offset.
    const Vec3 target = add(state.feet[side].position, sub(pos[leg.ankle], toe));
    if (length(sub(target, pos[leg.ankle])) > 1e-9 * unlock_radius_) solve(leg, target, channels, rot, pos);
  }
}

}  // namespace motion
