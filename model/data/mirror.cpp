// Left/right mirroring across the x = 0 plane, as training augmentation.
#include <cmath>
#include <string>

#include "model/data/error.h"
#include "model/data/features.h"

namespace motion {
namespace {

// `name` with `from` swapped for `to` at its start (`prefix`) or end; empty when it has no such part.
std::string swapped(const std::string& name, const std::string& from, const std::string& to, bool prefix) {
  if (name.size() < from.size()) return "";
  if (prefix) return name.compare(0, from.size(), from) == 0 ? to + name.substr(from.size()) : "";
  const size_t stem = name.size() - from.size();
  return name.compare(stem, from.size(), from) == 0 ? name.substr(0, stem) + to : "";
}

}  // namespace

std::vector<int> mirror_pairs(const Skeleton& sk) {
  static const struct { const char *a, *b; bool prefix; } swaps[] = {
      {"Left", "Right", true}, {"left", "right", true}, {"L", "R", true}, {"l", "r", true}, {"_L", "_R", false}};
  std::vector<int> pair(sk.joints.size());
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const std::string& name = sk.joints[j].name;
    pair[j] = static_cast<int>(j);
    for (const auto& s : swaps) {
      for (int dir = 0; dir < 2; ++dir) {
        const std::string to = swapped(name, dir ? s.b : s.a, dir ? s.a : s.b, s.prefix);
        const int other = to.empty() ? -1 : sk.find(to);
        if (other >= 0 && pair[j] == static_cast<int>(j)) pair[j] = other;
      }
      if (pair[j] != static_cast<int>(j)) break;
    }
  }
  return pair;
}

bool mirror_keeps_rig(const Skeleton& sk) {
  const double min_cos = std::cos(25 * kDegToRad);
  const std::vector<int> pair = mirror_pairs(sk);
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const Vec3 &own = sk.joints[j].offset, &src = sk.joints[pair[j]].offset;
    const Vec3 mirrored{-src[0], src[1], src[2]};
    const double dot = own[0] * mirrored[0] + own[1] * mirrored[1] + own[2] * mirrored[2];
    const double lengths = std::hypot(own[0], own[1], own[2]) * std::hypot(src[0], src[1], src[2]);
    if (lengths > 1e-18 && dot < min_cos * lengths) return false;
  }
  return true;
}

Motion mirror(const Motion& motion) {
  const Skeleton& sk = motion.skeleton;
  const std::vector<int> pair = mirror_pairs(sk);
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const Joint &a = sk.joints[j], &b = sk.joints[pair[j]];
    const int pa = a.parent < 0 ? -1 : pair[a.parent];
    if (pair[pair[j]] != static_cast<int>(j) || a.channels != b.channels || pa != b.parent ||
        a.has_end_site != b.has_end_site)
      throw InvalidArgument("mirror: joints " + a.name + " and " + b.name + " are not mirror images (parents, channels or end sites differ)");
  }
  Motion out = motion;
  std::vector<int> first(sk.joints.size());
  for (size_t j = 0; j < sk.joints.size(); ++j) first[j] = sk.channel_offset(static_cast<int>(j));
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const Joint& src = sk.joints[pair[j]];
    Joint& dst = out.skeleton.joints[j];
    dst.offset = {-src.offset[0], src.offset[1], src.offset[2]};
    dst.end_site = {-src.end_site[0], src.end_site[1], src.end_site[2]};
  }
  // Reflecting by S = diag(-1, 1, 1): S Rx(a) S = Rx(a), S Ry(a) S = Ry(-a), S Rz(a) S = Rz(-a).
  for (int f = 0; f < motion.frames; ++f) {
    const double* in = motion.frame(f);
    double* o = out.frame(f);
    for (size_t j = 0; j < sk.joints.size(); ++j) {
      const Joint& joint = sk.joints[j];
      for (size_t c = 0; c < joint.channels.size(); ++c) {
        const Channel ch = joint.channels[c];
        const double v = in[first[pair[j]] + c];
        const bool negate = ch == Channel::kXposition || ch == Channel::kYrotation || ch == Channel::kZrotation;
        o[first[j] + c] = negate ? -v : v;
      }
    }
  }
  return out;
}

}  // namespace motion
