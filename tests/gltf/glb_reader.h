#pragma once
// A small glTF 2.0 binary reader for the tests, written apart from model/data/gltf_writer.cpp so
// that loading a file back checks the writer instead of repeating it: the GLB container, float
// accessors, and the nodes' world positions at one keyframe of the first animation.
#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <vector>

namespace motion::test {

struct Glb {
  nlohmann::json gltf;
  std::string bin;
};

// Throws std::runtime_error for a malformed container.
Glb read_glb(const std::string& bytes);
// The accessor's values as floats (FLOAT components only), count * components of them.
std::vector<float> accessor_floats(const Glb& glb, int accessor);
// World position (metres) of every node at keyframe `frame` of animation 0: each node's rest
// translation and rotation, replaced by the animation's output at that keyframe where a channel
// targets it.
std::vector<std::array<double, 3>> node_world_positions(const Glb& glb, int frame);

}  // namespace motion::test
