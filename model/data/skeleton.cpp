#include "model/data/skeleton.h"

namespace motion {

const char* channel_name(Channel c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  return names[static_cast<int>(c)];
}

int Skeleton::channel_count() const {
  int n = 0;
  for (const Joint& j : joints) n += static_cast<int>(j.channels.size());
  return n;
}

int Skeleton::channel_offset(int joint) const {
  int n = 0;
  for (int j = 0; j < joint; ++j) n += static_cast<int>(joints[j].channels.size());
  return n;
}

int Skeleton::find(const std::string& name) const {
  for (size_t j = 0; j < joints.size(); ++j)
    if (joints[j].name == name) return static_cast<int>(j);
  return -1;
}

std::vector<std::string> Skeleton::channel_names() const {
  std::vector<std::string> names;
  for (const Joint& j : joints)
    for (Channel c : j.channels) names.push_back(j.name + "." + channel_name(c));
  return names;
}

bool same_layout(const Skeleton& a, const Skeleton& b) {
  if (a.joints.size() != b.joints.size()) return false;
  for (size_t j = 0; j < a.joints.size(); ++j)
    if (a.joints[j].name != b.joints[j].name || a.joints[j].parent != b.joints[j].parent ||
        a.joints[j].channels != b.joints[j].channels)
      return false;
  return true;
}

}  // namespace motion
