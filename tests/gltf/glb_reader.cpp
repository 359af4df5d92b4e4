#include "tests/gltf/glb_reader.h"

#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace motion::test {
namespace {

uint32_t u32(const std::string& b, size_t at) {
  if (at + 4 > b.size()) throw std::runtime_error("glb: truncated at byte " + std::to_string(at));
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

using Mat = std::array<double, 9>;  // row-major
using Vec = std::array<double, 3>;

// Unit quaternion x y z w -> rotation matrix.
Mat rotation(const std::array<double, 4>& q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
          2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
          2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)};
}
Mat mul(const Mat& a, const Mat& b) {
  Mat r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}
Vec rotate(const Mat& m, const Vec& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

}  // namespace

Glb read_glb(const std::string& b) {
  if (u32(b, 0) != 0x46546C67 || u32(b, 4) != 2) throw std::runtime_error("glb: not a glTF 2 binary");
  if (u32(b, 8) != b.size()) throw std::runtime_error("glb: header length differs from the file's");
  const uint32_t json_length = u32(b, 12);
  if (u32(b, 16) != 0x4E4F534A) throw std::runtime_error("glb: first chunk is not JSON");
  Glb glb;
  glb.gltf = nlohmann::json::parse(b.substr(20, json_length));
  const size_t bin_at = 20 + json_length;
  if (bin_at < b.size()) {
    if (u32(b, bin_at + 4) != 0x004E4942) throw std::runtime_error("glb: second chunk is not BIN");
    glb.bin = b.substr(bin_at + 8, u32(b, bin_at));
  }
  return glb;
}

std::vector<float> accessor_floats(const Glb& glb, int index) {
  const auto& a = glb.gltf.at("accessors").at(index);
  if (a.at("componentType") != 5126) throw std::runtime_error("glb: accessor is not FLOAT");
  const std::string type = a.at("type");
  const size_t n = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 16;
  const auto& view = glb.gltf.at("bufferViews").at(a.at("bufferView").get<int>());
  const size_t at = view.value("byteOffset", 0) + a.value("byteOffset", 0);
  const size_t count = a.at("count").get<size_t>() * n;
  if (at + count * 4 > glb.bin.size()) throw std::runtime_error("glb: accessor beyond the buffer");
  std::vector<float> out(count);
  std::memcpy(out.data(), glb.bin.data() + at, count * 4);
  return out;
}

std::vector<std::array<double, 3>> node_world_positions(const Glb& glb, int frame) {
  const auto& nodes = glb.gltf.at("nodes");
  std::vector<Vec> t(nodes.size(), Vec{});
  std::vector<std::array<double, 4>> q(nodes.size(), {0, 0, 0, 1});
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].contains("translation")) t[i] = nodes[i]["translation"].get<Vec>();
    if (nodes[i].contains("rotation")) q[i] = nodes[i]["rotation"].get<std::array<double, 4>>();
  }
  const auto& anim = glb.gltf.at("animations").at(0);
  for (const auto& c : anim.at("channels")) {
    const auto& sampler = anim.at("samplers").at(c.at("sampler").get<int>());
    const std::vector<float> v = accessor_floats(glb, sampler.at("output"));
    const int node = c.at("target").at("node");
    if (c.at("target").at("path") == "translation")
      for (int k = 0; k < 3; ++k) t[node][k] = v.at(3 * frame + k);
    if (c.at("target").at("path") == "rotation")
      for (int k = 0; k < 4; ++k) q[node][k] = v.at(4 * frame + k);
  }
  std::vector<int> parent(nodes.size(), -1);
  for (size_t i = 0; i < nodes.size(); ++i)
    for (const auto& child : nodes[i].value("children", nlohmann::json::array())) parent[child] = static_cast<int>(i);
  std::vector<Vec> world(nodes.size());
  std::vector<Mat> rot(nodes.size());
  std::vector<bool> done(nodes.size(), false);
  // Parents first, however the nodes are ordered.
  for (size_t pass = 0; pass < nodes.size(); ++pass)
    for (size_t i = 0; i < nodes.size(); ++i) {
      if (done[i] || (parent[i] >= 0 && !done[parent[i]])) continue;
      const Mat local = rotation(q[i]);
      if (parent[i] < 0) {
        rot[i] = local;
        world[i] = t[i];
      } else {
        rot[i] = mul(rot[parent[i]], local);
        const Vec d = rotate(rot[parent[i]], t[i]);
        world[i] = {world[parent[i]][0] + d[0], world[parent[i]][1] + d[1], world[parent[i]][2] + d[2]};
      }
      done[i] = true;
    }
  return world;
}

}  // namespace motion::test
