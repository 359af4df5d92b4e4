#pragma once
// Builds the projector's pose database (model/generate/motion_filters.h) from a dataset's
// training clips; torch does the principal directions. Written beside the weights at every
// checkpoint whose config has filters.projection > 0, and by `motion-train export --filters`.
#include <string>

#include <nlohmann/json.hpp>

#include "model/data/dataset.h"
#include "model/generate/motion_filters.h"

namespace motion {

// Every `filters.projection_stride`-th frame (from the second to the last but one) of the train
// split's clips at resampling phase 0 (mirrored copies included), with its successor: their
// non-constant features except the root's path.
PoseDatabase build_pose_database(const Dataset& dataset, const FilterConfig& filters);
// The file's bytes (native weights format), and the manifest's "pose_database" entry for them.
std::string pose_database_bytes(const PoseDatabase& db);
nlohmann::json pose_database_entry(const std::string& bytes, const PoseDatabase& db);

}  // namespace motion
