#pragma once
// Which features find the real clip nearest to a state of the model's own in recovery training
// (TrainConfig::recovery_match and recovery_ignore).
#include <string>
#include <vector>

#include "model/data/features.h"

namespace motion {

// Per feature of `layout`: whether the match reads it. `modelled` marks the features the network
// models (constant ones never are); "body" leaves out the root's path; every joint named in
// `ignore` is left out with all joints below it. InvalidArgument names an unknown joint or the
// root (which would leave nothing to match).
std::vector<bool> recovery_key(const FeatureLayout& layout, const std::vector<bool>& modelled,
                               const std::string& match, const std::vector<std::string>& ignore);

}  // namespace motion
