#include "model/generate/foot_lock.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/data/vec3.h"
#include "model/generate/leg_ik.h"
#include "model/generate/motion_filters.h"

namespace motion {

using namespace vec;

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
    static_cast<LegChain&>(leg) = leg_chain(skeleton_, feet[side][0].joint, "foot lock");
    std::vector<std::string> names;
    for (const FootPoint& p : leg.points) names.push_back(point_name(skeleton_, p));
    if (ground.points[side] != names)
      throw InvalidArgument(fmt::format("foot lock: the model's foot ground is for points {}, the skeleton's {} foot has {}",
                                        fmt::join(ground.points[side], ", "), side ? "right" : "left", fmt::join(names, ", ")));
    leg.ground = ground.height[side];
    for (const FootPoint& p : leg.points)
      for (int j = p.joint; j >= 0 && !chain_[j]; j = skeleton_.joints[j].parent) chain_[j] = 1;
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
    if (length(sub(target, pos[leg.ankle])) > 1e-9 * unlock_radius_) solve_leg(skeleton_, leg, target, channels, rot, pos);
  }
}

}  // namespace motion
