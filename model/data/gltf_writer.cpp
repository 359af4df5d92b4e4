#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "model/data/error.h"
#include "model/data/gltf.h"
#include "model/data/kinematics.h"

namespace motion {
namespace {

using json = nlohmann::json;

constexpr int kFloat = 5126, kUnsignedShort = 5123;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

int components(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  return 16;  // MAT4
}

// The binary chunk, and a buffer view and an accessor over it for each array added.
class GlbBuffer {
 public:
  // Vertex attributes and animation inputs need min and max; `target` 0: none (animation data).
  int add_floats(const std::vector<float>& v, const std::string& type, int target, bool min_max) {
    json a = accessor(add_view(v.data(), v.size() * sizeof(float), target), kFloat, v.size(), type);
    if (min_max) {
      const int n = components(type);
      std::vector<float> lo(n, INFINITY), hi(n, -INFINITY);
      for (size_t i = 0; i < v.size(); ++i) {
        lo[i % n] = std::min(lo[i % n], v[i]);
        hi[i % n] = std::max(hi[i % n], v[i]);
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    accessors.push_back(std::move(a));
    return static_cast<int>(accessors.size()) - 1;
  }
  int add_u16(const std::vector<uint16_t>& v, const std::string& type, int target) {
    accessors.push_back(accessor(add_view(v.data(), v.size() * 2, target), kUnsignedShort, v.size(), type));
    return static_cast<int>(accessors.size()) - 1;
  }
  json views = json::array(), accessors = json::array();
  std::string bytes;

 private:
  json accessor(int view, int component, size_t values, const std::string& type) const {
    return {{"bufferView", view}, {"componentType", component},
            {"count", values / components(type)}, {"type", type}};
  }
  // Each view starts on a 4-byte boundary, as every accessor's component needs.
  int add_view(const void* data, size_t size, int target) {
    bytes.resize((bytes.size() + 3) / 4 * 4, '\0');
    json view = {{"buffer", 0}, {"byteOffset", bytes.size()}, {"byteLength", size}};
    if (target != 0) view["target"] = target;
    bytes.append(static_cast<const char*>(data), size);
    views.push_back(std::move(view));
    return static_cast<int>(views.size()) - 1;
  }
};

Vec3 scaled(const Vec3& v, double s) { return {v[0] * s, v[1] * s, v[2] * s}; }
Vec3 plus(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 minus(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Every joint's rest position in metres (BVH rest rotations are the identity).
std::vector<Vec3> rest_positions(const Skeleton& sk) {
  std::vector<Vec3> p(sk.joints.size());
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const Vec3 o = scaled(sk.joints[j].offset, sk.unit_metres);
    p[j] = sk.joints[j].parent < 0 ? o : plus(p[sk.joints[j].parent], o);
  }
  return p;
}

// The bone mesh: an octahedron from each joint to each child (and end site), bound wholly to
// the joint it hangs from, as Blender draws bones.
struct BoneMesh {
  std::vector<float> positions, weights;
  std::vector<uint16_t> joints, indices;
  void add(const Vec3& head, const Vec3& tail, int joint) {
    const double length = norm(minus(tail, head));
    if (length < 1e-6) return;
    const Vec3 d = scaled(minus(tail, head), 1 / length);
    const Vec3 side = std::abs(d[1]) < 0.9 ? Vec3{0, 1, 0} : Vec3{1, 0, 0};
    const Vec3 u = scaled(cross(d, side), 1 / norm(cross(d, side))), w = cross(d, u);
    const Vec3 centre = plus(head, scaled(d, 0.2 * length));
    const double r = 0.08 * length;
    const uint16_t base = static_cast<uint16_t>(positions.size() / 3);
    std::vector<Vec3> v = {head, tail};
    for (int i = 0; i < 4; ++i)
      v.push_back(plus(centre, plus(scaled(u, r * std::cos(i * kPi / 2)), scaled(w, r * std::sin(i * kPi / 2)))));
    for (const Vec3& p : v) {
      for (double c : p) positions.push_back(static_cast<float>(c));
      joints.insert(joints.end(), {static_cast<uint16_t>(joint), 0, 0, 0});
      weights.insert(weights.end(), {1, 0, 0, 0});
    }
    for (uint16_t i = 0; i < 4; ++i) {
      const uint16_t a = base + 2 + i, b = base + 2 + (i + 1) % 4;
      indices.insert(indices.end(), {base, b, a, static_cast<uint16_t>(base + 1), a, b});
    }
  }
};

BoneMesh bone_mesh(const Skeleton& sk, const std::vector<Vec3>& rest) {
  BoneMesh mesh;
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const Joint& joint = sk.joints[j];
    if (joint.parent >= 0) mesh.add(rest[joint.parent], rest[j], joint.parent);
    if (joint.has_end_site)
      mesh.add(rest[j], plus(rest[j], scaled(joint.end_site, sk.unit_metres)), static_cast<int>(j));
  }
  if (mesh.indices.empty()) throw InvalidArgument("glTF: the skeleton has no bone to draw");
  return mesh;
}

// Nodes: one per joint (the skin's joints), then each end site, then the mesh's node.
json skeleton_nodes(const Skeleton& sk) {
  json nodes = json::array();
  for (const Joint& j : sk.joints)
    nodes.push_back({{"name", j.name}, {"translation", scaled(j.offset, sk.unit_metres)}});
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const int parent = sk.joints[j].parent;
    if (parent >= 0) nodes[parent]["children"].push_back(j);
  }
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    if (!sk.joints[j].has_end_site) continue;
    nodes[j]["children"].push_back(nodes.size());
    nodes.push_back({{"name", sk.joints[j].name + "_end"},
                     {"translation", scaled(sk.joints[j].end_site, sk.unit_metres)}});
  }
  return nodes;
}

// The skinned mesh, its skin (inverse bind matrices: the rest positions negated) and material.
void add_skin(const Skeleton& sk, GlbBuffer& buf, json& gltf) {
  const std::vector<Vec3> rest = rest_positions(sk);
  const BoneMesh mesh = bone_mesh(sk, rest);
  json primitive = {{"attributes",
                     {{"POSITION", buf.add_floats(mesh.positions, "VEC3", kArrayBuffer, true)},
                      {"JOINTS_0", buf.add_u16(mesh.joints, "VEC4", kArrayBuffer)},
                      {"WEIGHTS_0", buf.add_floats(mesh.weights, "VEC4", kArrayBuffer, false)}}},
                    {"indices", buf.add_u16(mesh.indices, "SCALAR", kElementArrayBuffer)},
                    {"material", 0}};
  std::vector<float> inverse_bind;
  for (const Vec3& p : rest)
    inverse_bind.insert(inverse_bind.end(), {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, static_cast<float>(-p[0]),
                                             static_cast<float>(-p[1]), static_cast<float>(-p[2]), 1});
  json joints = json::array();
  for (size_t j = 0; j < sk.joints.size(); ++j) joints.push_back(j);
  gltf["skins"] = {{{"name", "skeleton"}, {"joints", joints}, {"skeleton", 0},
                    {"inverseBindMatrices", buf.add_floats(inverse_bind, "MAT4", 0, false)}}};
  gltf["meshes"] = {{{"name", "bones"}, {"primitives", {primitive}}}};
  gltf["materials"] = {{{"name", "bone"}, {"doubleSided", true},
                        {"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.8, 0.8, 1.0}}}}}};
  gltf["nodes"].push_back({{"name", "bones"}, {"mesh", 0}, {"skin", 0}});
  gltf["scenes"] = {{{"nodes", {0, gltf["nodes"].size() - 1}}}};
  gltf["scene"] = 0;
}

// A joint's rotation per frame as x y z w, each on the side nearest the frame before (LINEAR
// interpolation between q and -q would swing the long way round).
std::vector<float> rotations(const Motion& m, size_t j) {
  const Joint& joint = m.skeleton.joints[j];
  const int offset = m.skeleton.channel_offset(static_cast<int>(j));
  std::vector<float> out;
  Quat prev{1, 0, 0, 0};
  for (int f = 0; f < m.frames; ++f) {
    Quat q = matrix_to_quat(joint_rotation(joint, m.frame(f) + offset));
    if (q[0] * prev[0] + q[1] * prev[1] + q[2] * prev[2] + q[3] * prev[3] < 0)
      for (double& c : q) c = -c;
    prev = q;
    out.insert(out.end(), {static_cast<float>(q[1]), static_cast<float>(q[2]),
                           static_cast<float>(q[3]), static_cast<float>(q[0])});
  }
  return out;
}

std::vector<float> translations(const Motion& m, size_t j) {
  const Joint& joint = m.skeleton.joints[j];
  const int offset = m.skeleton.channel_offset(static_cast<int>(j));
  std::vector<float> out;
  for (int f = 0; f < m.frames; ++f)
    for (double c : scaled(joint_translation(joint, m.frame(f) + offset), m.skeleton.unit_metres))
      out.push_back(static_cast<float>(c));
  return out;
}

void add_animation(const Motion& m, const std::string& name, GlbBuffer& buf, json& gltf) {
  std::vector<float> times(m.frames);
  for (int f = 0; f < m.frames; ++f) times[f] = static_cast<float>(f * m.frame_time);
  const int input = buf.add_floats(times, "SCALAR", 0, true);
  json samplers = json::array(), channels = json::array();
  auto add = [&](size_t node, const char* path, const std::vector<float>& values, const char* type) {
    channels.push_back({{"sampler", samplers.size()}, {"target", {{"node", node}, {"path", path}}}});
    samplers.push_back({{"input", input}, {"output", buf.add_floats(values, type, 0, false)},
                        {"interpolation", "LINEAR"}});
  };
  for (size_t j = 0; j < m.skeleton.joints.size(); ++j) {
    const Joint& joint = m.skeleton.joints[j];
    const bool rotates = std::any_of(joint.channels.begin(), joint.channels.end(), is_rotation);
    const bool moves = std::any_of(joint.channels.begin(), joint.channels.end(),
                                   [](Channel c) { return !is_rotation(c); });
    if (moves) add(j, "translation", translations(m, j), "VEC3");
    if (rotates) add(j, "rotation", rotations(m, j), "VEC4");
  }
  if (!channels.empty())
    gltf["animations"] = {{{"name", name}, {"samplers", samplers}, {"channels", channels}}};
}

void append_u32(std::string& out, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);  // glb is little-endian, as every target of this project is
  out.append(b, 4);
}

// The GLB container: a 12-byte header, the JSON chunk (padded with spaces), the BIN chunk.
std::string glb_container(const json& gltf, std::string bin) {
  std::string text = gltf.dump();
  text.resize((text.size() + 3) / 4 * 4, ' ');
  bin.resize((bin.size() + 3) / 4 * 4, '\0');
  std::string out;
  append_u32(out, 0x46546C67);  // "glTF"
  append_u32(out, 2);
  append_u32(out, static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
  append_u32(out, static_cast<uint32_t>(text.size()));
  append_u32(out, 0x4E4F534A);  // "JSON"
  out += text;
  append_u32(out, static_cast<uint32_t>(bin.size()));
  append_u32(out, 0x004E4942);  // "BIN\0"
  out += bin;
  return out;
}

}  // namespace

std::string write_glb(const Motion& motion, const GltfOptions& options) {
  const Skeleton& sk = motion.skeleton;
  if (sk.joints.empty()) throw InvalidArgument("glTF: the skeleton has no joints");
  if (sk.joints.size() > 65535) throw InvalidArgument("glTF: more than 65535 joints");
  if (motion.frames < 1) throw InvalidArgument("glTF: the motion has no frames");
  json gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", options.generator}};
  if (!options.data_sources.empty()) {
    gltf["asset"]["copyright"] = licence_notice(options.data_sources);
    json sources = json::array();
    for (const DataSource& d : options.data_sources)
      sources.push_back({{"release", d.release}, {"dataset", d.dataset}, {"licence", d.licence},
                         {"commercial_use", d.commercial_use}, {"attribution", d.attribution}});
    gltf["asset"]["extras"] = {{"data_sources", sources},
                               {"commercial_use", commercial_use(options.data_sources)}};
  }
  gltf["nodes"] = skeleton_nodes(sk);
  GlbBuffer buf;
  add_skin(sk, buf, gltf);
  add_animation(motion, options.animation_name, buf, gltf);
  gltf["bufferViews"] = buf.views;
  gltf["accessors"] = buf.accessors;
  buf.bytes.resize((buf.bytes.size() + 3) / 4 * 4, '\0');
  gltf["buffers"] = {{{"byteLength", buf.bytes.size()}}};
  return glb_container(gltf, std::move(buf.bytes));
}

}  // namespace motion
