#pragma once
// BVH file text from a session's skeleton and its frames of channel values.
#include <string>
#include <vector>

namespace motion::client {

// `hierarchy` is Skeleton.bvh_hierarchy; `values` holds frames * channels numbers, frame after
// frame; `fps` the model's frame rate. Throws std::invalid_argument for a ragged frame buffer.
std::string bvh_text(const std::string& hierarchy, int channels, const std::vector<float>& values,
                     double fps);

}  // namespace motion::client
