// Left/right mirroring across the x = 0 plane, as training augmentation.
#include <string>

#include "model/data/error.h"
#include "model/data/features.h"

namespace motion {
namespace {

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }

}  // namespace

std::vector<int> mirror_pairs(const Skeleton& sk) {
  static const std::pair<const char*, const char*> swaps[] = {
      {"Left", "Right"}, {"left", "right"}, {"L", "R"}, {"l", "r"}};
  std::vector<int> pair(sk.joints.size());
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const std::string& name = sk.joints[j].name;
    pair[j] = static_cast<int>(j);
    for (auto [a, b] : swaps) {
      for (int dir = 0; dir < 2; ++dir) {
        const std::string from = dir ? b : a, to = dir ? a : b;
        if (!starts_with(name, from)) continue;
        const int other = sk.find(to + name.substr(from.size()));
        if (other >= 0 && pair[j] == static_cast<int>(j)) pair[j] = other;
      }
      if (pair[j] != static_cast<int>(j)) break;
    }
  }
  return pair;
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
