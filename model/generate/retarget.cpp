#include "model/generate/retarget.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"
#include "model/data/vec3.h"
#include "model/generate/rig_names.h"

namespace motion {

using namespace vec;

namespace {

constexpr Role kLegRoles[2][3] = {{Role::kLeftThigh, Role::kLeftShin, Role::kLeftFoot},
                                  {Role::kRightThigh, Role::kRightShin, Role::kRightFoot}};

int role_index(Role r) { return static_cast<int>(r); }

// Channel values of the rest pose: rotations 0, position channels holding the OFFSET they
// replace (kinematics.h), so every joint stands where the hierarchy puts it.
std::vector<double> rest_channels(const Skeleton& sk) {
  std::vector<double> v;
  for (const Joint& j : sk.joints)
    for (Channel c : j.channels) v.push_back(is_rotation(c) ? 0 : j.offset[channel_axis(c)]);
  return v;
}

std::vector<Vec3> rest_positions(const Skeleton& sk) {
  std::vector<Mat3> rot;
  std::vector<Vec3> pos;
  forward_kinematics(sk, rest_channels(sk).data(), rot, pos);
  return pos;
}

bool descends(const Skeleton& sk, int joint, int ancestor) {
  for (int j = joint; j >= 0; j = sk.joints[j].parent)
    if (j == ancestor) return true;
  return false;
}

double leg_length(const std::vector<Vec3>& rest, const std::vector<int>& roles) {
  double sum = 0;
  for (const auto& side : kLegRoles)
    for (int b = 0; b < 2; ++b) sum += length(sub(rest[roles[role_index(side[b + 1])]], rest[roles[role_index(side[b])]]));
  return sum / 2;
}

// Where a joint's bone points in the rest pose when nothing matched lies below it: its one child,
// else its End Site (a foot without toe joints); false for none or several children.
bool tip(const Skeleton& sk, int j, const std::vector<Vec3>& rest, Vec3& direction) {
  int child = -1, children = 0;
  for (size_t c = j + 1; c < sk.joints.size(); ++c)
    if (sk.joints[c].parent == j) child = static_cast<int>(c), ++children;
  if (children == 1) direction = sub(rest[child], rest[j]);
  else if (children == 0 && sk.joints[j].has_end_site)
    direction = {sk.joints[j].end_site[0], sk.joints[j].end_site[1], sk.joints[j].end_site[2]};
  else return false;
  return length(direction) > 0;
}

// The columns e1 = p, e2 = q made perpendicular to p, e3 = e1 x e2; false when p, q are parallel.
bool frame(const Vec3& p, const Vec3& q, Mat3& f) {
  const Vec3 e1 = unit(p);
  const Vec3 e2 = sub(q, scale(e1, dot(q, e1)));
  if (length(e2) < 1e-6 * length(q)) return false;
  const Vec3 u2 = unit(e2), e3 = cross(e1, u2);
  f = {e1[0], u2[0], e3[0], e1[1], u2[1], e3[1], e1[2], u2[2], e3[2]};
  return true;
}

}  // namespace

Skeleton parse_rig(const RigSpec& spec) {
  if (!spec.bvh_hierarchy.empty() && !spec.preset.empty())
    throw InvalidArgument("target_rig: give bvh_hierarchy or preset, not both");
  std::string text = spec.bvh_hierarchy;
  if (!spec.preset.empty()) {
    text = rig_preset_hierarchy(spec.preset);
    if (text.empty())
      throw InvalidArgument(fmt::format("target_rig.preset: unknown preset '{}' (known: {})", spec.preset,
                                        fmt::join(rig_presets(), ", ")));
  }
  if (text.empty()) throw InvalidArgument("target_rig: needs bvh_hierarchy or preset");
  if (text.size() > kMaxRigBytes)
    throw InvalidArgument(fmt::format("target_rig.bvh_hierarchy: {} bytes, more than the {} a rig may have",
                                      text.size(), kMaxRigBytes));
  if (text.find("MOTION") == std::string::npos) text += "\nMOTION\nFrames: 0\nFrame Time: 0.033333\n";
  Motion m;
  try {
    m = parse_bvh(text, "target_rig.bvh_hierarchy");
  } catch (const std::exception& e) {
    throw InvalidArgument(e.what());
  }
  if (m.skeleton.joints.size() > kMaxRigJoints)
    throw InvalidArgument(fmt::format("target_rig.bvh_hierarchy: {} joints, more than the {} a rig may have",
                                      m.skeleton.joints.size(), kMaxRigJoints));
  return m.skeleton;
}

Retarget::Retarget(const Skeleton& model, const Skeleton& rig, const std::map<std::string, std::string>& joint_map)
    : model_(model), rig_(rig), rig_roles_(find_roles(rig)), model_roles_(find_roles(model)) {
  if (rig_.joints.empty()) throw InvalidArgument("target rig: has no joints");
  match(joint_map);
  check_legs();
  align_rest();
  rest_ = rest_channels(rig_);
  euler_.assign(rig_.joints.size(), Vec3{});
}

void Retarget::match(const std::map<std::string, std::string>& joint_map) {
  match_.assign(rig_.joints.size(), -1);
  for (int r = 0; r < kRoleCount; ++r)
    if (rig_roles_[r] >= 0 && model_roles_[r] >= 0) match_[rig_roles_[r]] = model_roles_[r];
  for (const auto& [rig_name, model_name] : joint_map) {
    const int j = rig_.find(rig_name);
    if (j < 0) throw InvalidArgument(fmt::format("target_rig.joint_map: the rig has no joint '{}'", rig_name));
    const int m = model_name.empty() ? -1 : model_.find(model_name);
    if (!model_name.empty() && m < 0) {
      std::vector<std::string> names;
      for (const Joint& mj : model_.joints) names.push_back(mj.name);
      throw InvalidArgument(fmt::format("target_rig.joint_map['{}']: the model has no joint '{}' (its joints: {})",
                                        rig_name, model_name, fmt::join(names, ", ")));
    }
    match_[j] = m;
  }
  std::vector<int> owner(model_.joints.size(), -1);
  for (size_t j = 0; j < rig_.joints.size(); ++j) {
    const int m = match_[j];
    if (m < 0) continue;
    if (owner[m] >= 0)
      throw InvalidArgument(fmt::format("target_rig: rig joints {} and {} both take the model's joint {}",
                                        rig_.joints[owner[m]].name, rig_.joints[j].name, model_.joints[m].name));
    owner[m] = static_cast<int>(j);
    matches_.push_back({rig_.joints[j].name, model_.joints[m].name});
  }
  if (matches_.empty()) {
    std::vector<std::string> names;
    for (size_t j = 0; j < rig_.joints.size() && j < 8; ++j) names.push_back(rig_.joints[j].name);
    throw InvalidArgument(fmt::format(
        "target_rig: none of the rig's {} joint names ({}{}) is one the name tables know (Mixamo, Unreal "
        "mannequin, CMU mb and daz, Bandai-Namco); name its joints in joint_map",
        rig_.joints.size(), fmt::join(names, ", "), rig_.joints.size() > 8 ? ", ..." : ""));
  }
}

// The hips and both legs must be matched, each leg a hip-knee-ankle chain (the IK's), and some
// joint at or above the hips must carry the root's translation.
void Retarget::check_legs() {
  std::vector<int> owner(model_.joints.size(), -1);
  for (size_t j = 0; j < rig_.joints.size(); ++j)
    if (match_[j] >= 0) owner[match_[j]] = static_cast<int>(j);
  auto rig_joint_for = [&](Role r) {
    const int m = model_roles_[role_index(r)];
    const int j = m >= 0 ? owner[m] : -1;
    if (j < 0)
      throw InvalidArgument(fmt::format(
          "target_rig: no rig joint takes the model's {} {} (the tables look for {}); a rig needs hips and two "
          "legs, or a joint_map entry naming them",
          role_name(r), m >= 0 ? model_.joints[m].name : "?", fmt::join(role_joint_names(r), ", ")));
    return j;
  };
  hips_ = rig_joint_for(Role::kHips);
  if (model_roles_[role_index(Role::kHips)] != 0)
    throw InvalidArgument("target_rig: the model's hips are not its root");
  for (int side = 0; side < 2; ++side) {
    const int thigh = rig_joint_for(kLegRoles[side][0]), shin = rig_joint_for(kLegRoles[side][1]);
    const int foot = rig_joint_for(kLegRoles[side][2]);
    legs_[side] = leg_chain(rig_, foot, "target_rig");
    if (legs_[side].knee != shin || legs_[side].hip != thigh)
      throw InvalidArgument(fmt::format("target_rig: {}'s parent must be {} and its parent {} (a two-bone leg)",
                                        rig_.joints[foot].name, rig_.joints[shin].name, rig_.joints[thigh].name));
    model_ankle_[side] = model_roles_[role_index(kLegRoles[side][2])];
    rig_roles_[role_index(kLegRoles[side][0])] = thigh;
    rig_roles_[role_index(kLegRoles[side][1])] = shin;
    rig_roles_[role_index(kLegRoles[side][2])] = foot;
  }
  std::array<int, 3> axes;
  for (size_t j = 0; j < rig_.joints.size(); ++j)
    if (match_[j] >= 0 && !euler_axes(rig_.joints[j], axes))
      throw InvalidArgument(fmt::format("target_rig: joint {} (the model's {}) needs three rotation channels about "
                                        "distinct axes", rig_.joints[j].name, model_.joints[match_[j]].name));
  auto translates = [&](int j) {
    int n = 0;
    for (Channel c : rig_.joints[j].channels) n += is_rotation(c) ? 0 : 1;
    return n == 3;
  };
  for (int j = rig_.joints[hips_].parent; j >= 0; j = rig_.joints[j].parent)
    if (match_[j] >= 0)
      throw InvalidArgument(fmt::format("target_rig: joint {} above the hips {} is matched; the hips must be the "
                                        "highest matched joint", rig_.joints[j].name, rig_.joints[hips_].name));
  carrier_ = translates(hips_) ? hips_ : translates(0) ? 0 : -1;
  if (carrier_ < 0)
    throw InvalidArgument(fmt::format("target_rig: neither the hips {} nor the root {} has three position channels "
                                      "to carry the root's motion", rig_.joints[hips_].name, rig_.joints[0].name));
  for (int j = hips_; j != carrier_; j = rig_.joints[j].parent)
    carrier_to_hips_ = add(carrier_to_hips_, Vec3{rig_.joints[j].offset[0], rig_.joints[j].offset[1], rig_.joints[j].offset[2]});
}

void Retarget::align_rest() {
  const std::vector<Vec3> model_rest = rest_positions(model_), rig_rest = rest_positions(rig_);
  align_.assign(rig_.joints.size(), identity());
  for (size_t j = 0; j < rig_.joints.size(); ++j) align_[j] = alignment(static_cast<int>(j), model_rest, rig_rest);
  scale_ = leg_length(rig_rest, rig_roles_) / leg_length(model_rest, model_roles_);
  if (!(scale_ > 0) || !std::isfinite(scale_))
    throw InvalidArgument("target_rig: its legs have no length in the rest pose");
}

// A matched joint's rest alignment: the rotation taking its rest directions to the matched
// joints below it onto the model's (the first two, in role order, fix it; one fixes it up to a
// twist, taken from the joint above); a joint without matched joints below lines up its tip
// (tip()) with the model joint's, else inherits the one above's.
Mat3 Retarget::alignment(int j, const std::vector<Vec3>& model_rest, const std::vector<Vec3>& rig_rest) const {
  const int parent = rig_.joints[j].parent;
  const Mat3 inherited = parent >= 0 ? align_[parent] : identity();
  const int m = match_[j];
  if (m < 0) return inherited;
  std::vector<std::pair<int, int>> below;  // (order, rig joint): the nearest matched joints below j
  for (size_t d = j + 1; d < rig_.joints.size(); ++d) {
    if (match_[d] < 0 || !descends(model_, match_[d], m)) continue;
    int up = rig_.joints[d].parent;
    while (up != j && up >= 0 && match_[up] < 0) up = rig_.joints[up].parent;
    if (up != j) continue;
    const auto role = std::find(rig_roles_.begin(), rig_roles_.end(), static_cast<int>(d));
    below.push_back({role != rig_roles_.end() ? static_cast<int>(role - rig_roles_.begin()) : kRoleCount + static_cast<int>(d),
                     static_cast<int>(d)});
  }
  std::sort(below.begin(), below.end());
  auto dirs = [&](int d) {
    return std::pair{sub(rig_rest[d], rig_rest[j]), sub(model_rest[match_[d]], model_rest[m])};
  };
  if (below.size() >= 2) {
    const auto [t1, s1] = dirs(below[0].second);
    const auto [t2, s2] = dirs(below[1].second);
    Mat3 ft, fs;
    if (frame(t1, t2, ft) && frame(s1, s2, fs)) return mul(fs, transpose(ft));
  }
  Vec3 t, s;
  if (!below.empty()) std::tie(t, s) = dirs(below[0].second);
  else if (!tip(rig_, j, rig_rest, t) || !tip(model_, m, model_rest, s)) return inherited;
  return mul(rotation_between(motion::apply(inherited, t), s), inherited);
}

void Retarget::apply(const double* model_channels, std::vector<double>& out) {
  forward_kinematics(model_, model_channels, model_rot_, model_pos_);
  out = rest_;
  set_rotations(out);
  const Vec3 hips = sub(scale(model_pos_[0], scale_), carrier_to_hips_);
  const Joint& carrier = rig_.joints[carrier_];
  double* v = out.data() + rig_.channel_offset(carrier_);
  for (size_t c = 0; c < carrier.channels.size(); ++c)
    if (!is_rotation(carrier.channels[c])) v[c] = hips[channel_axis(carrier.channels[c])];
  place_feet(out);
}

// World rotation of a matched joint: its model joint's, times the rest alignment; an unmatched
// joint's local rotation stays the rest's (identity).
void Retarget::set_rotations(std::vector<double>& out) {
  rig_world_.resize(rig_.joints.size());
  std::array<int, 3> axes;
  for (size_t j = 0; j < rig_.joints.size(); ++j) {
    const int parent = rig_.joints[j].parent;
    const Mat3 up = parent >= 0 ? rig_world_[parent] : identity();
    if (match_[j] < 0) {
      rig_world_[j] = up;
      continue;
    }
    rig_world_[j] = mul(model_rot_[match_[j]], align_[j]);
    const Joint& joint = rig_.joints[j];
    euler_axes(joint, axes);
    euler_[j] = matrix_to_euler(axes, mul(transpose(up), rig_world_[j]), euler_[j]);
    double* v = out.data() + rig_.channel_offset(static_cast<int>(j));
    int n = 0;
    for (size_t c = 0; c < joint.channels.size(); ++c)
      if (is_rotation(joint.channels[c]) && n < 3) v[c] = euler_[j][n++] / kDegToRad;
  }
}

// Each ankle where the model's is, scaled: the rig stands on the model's floor scaled, and a foot
// the model plants stays planted however the rig's thigh, shin and hips differ.
void Retarget::place_feet(std::vector<double>& out) {
  forward_kinematics(rig_, out.data(), rig_world_, rig_pos_);
  for (int side = 0; side < 2; ++side) {
    const Vec3 target = scale(model_pos_[model_ankle_[side]], scale_);
    const LegChain& leg = legs_[side];
    if (length(sub(target, rig_pos_[leg.ankle])) > 1e-6) solve_leg(rig_, leg, target, out, rig_world_, rig_pos_);
  }
}

}  // namespace motion
