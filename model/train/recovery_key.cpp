#include "model/train/recovery_key.h"

#include <algorithm>

#include "model/data/error.h"

namespace motion {

std::vector<bool> recovery_key(const FeatureLayout& layout, const std::vector<bool>& modelled,
                               const std::string& match, const std::vector<std::string>& ignore) {
  const Skeleton& skeleton = layout.skeleton;
  std::vector<bool> ignored(skeleton.joints.size(), false);
  for (const std::string& name : ignore) {
    const int j = skeleton.find(name);
    if (j < 0) throw InvalidArgument("train config: recovery_ignore: the skeleton has no joint '" + name + "'");
    if (skeleton.joints[j].parent < 0)
      throw InvalidArgument("train config: recovery_ignore: '" + name +
                            "' is the root, which would leave nothing to match");
    ignored[j] = true;
  }
  for (size_t j = 0; j < ignored.size(); ++j)  // parents precede children
    if (skeleton.joints[j].parent >= 0 && ignored[skeleton.joints[j].parent]) ignored[j] = true;
  std::vector<bool> key(modelled);
  for (int f = 0; f < layout.dim(); ++f)
    if (ignored[layout.joint_of[f]]) key[f] = false;
  if (match == "body") {
    const auto path = key.begin() + FeatureLayout::kPathBegin;
    std::fill(path, path + FeatureLayout::kPathSize, false);
  }
  return key;
}

}  // namespace motion
