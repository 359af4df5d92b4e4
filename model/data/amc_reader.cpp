// AMC (Acclaim motion) reader, converting to the BVH-style skeleton of asf_skeleton().
#include <cmath>
#include <unordered_map>

#include "model/data/asf_amc.h"
#include "model/data/error.h"
#include "model/data/rotation.h"
#include "model/data/text_scan.h"

namespace motion {
namespace {

const std::array<int, 3> kZYX = {2, 1, 0};

int axis_of(char c) { return c == 'X' || c == 'x' ? 0 : c == 'Y' || c == 'y' ? 1 : 2; }

// Rotation applying the angles in `order` ("XYZ": x first, so C = Rz * Ry * Rx), degrees.
Mat3 ordered_rotation(const std::string& order, const std::array<double, 3>& xyz_degrees) {
  Mat3 r = identity();
  for (char c : order) r = mul(axis_rotation(axis_of(c), xyz_degrees[axis_of(c)] * kDegToRad), r);
  return r;
}

Joint rotation_joint(const std::string& name, int parent, const Vec3& offset) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  return j;
}

}  // namespace

Skeleton asf_skeleton(const Asf& asf) {
  Skeleton sk;
  sk.unit_metres = asf.unit_metres();
  Joint root = rotation_joint("root", -1, asf.root_position);
  root.channels.insert(root.channels.begin(), {Channel::kXposition, Channel::kYposition, Channel::kZposition});
  sk.joints.push_back(root);
  std::vector<int> joint_of(asf.bones.size(), -1);
  std::vector<bool> is_parent(asf.bones.size());
  for (const AsfBone& b : asf.bones)
    if (b.parent >= 0) is_parent[b.parent] = true;
  for (int bi : asf.order) {
    const AsfBone& b = asf.bones[bi];
    Vec3 offset{};
    if (b.parent >= 0) {
      const AsfBone& p = asf.bones[b.parent];
      offset = {p.direction[0] * p.length, p.direction[1] * p.length, p.direction[2] * p.length};
    }
    joint_of[bi] = static_cast<int>(sk.joints.size());
    sk.joints.push_back(rotation_joint(b.name, b.parent < 0 ? 0 : joint_of[b.parent], offset));
    if (!is_parent[bi]) {
      sk.joints.back().has_end_site = true;
      sk.joints.back().end_site = {b.direction[0] * b.length, b.direction[1] * b.length, b.direction[2] * b.length};
    }
  }
  return sk;
}

Motion parse_amc(const Asf& asf, const std::string& amc_text, const std::string& amc_name) {
  check_text(amc_text, amc_name);
  Lines lines(amc_text, amc_name);
  Motion m;
  m.skeleton = asf_skeleton(asf);
  m.frame_time = 1.0 / 120;  // AMC carries no rate; CMU captured at 120 fps
  const int channels = m.skeleton.channel_count();

  // Slot 0 is the root, slot 1 + k the k-th bone of asf.order.
  std::unordered_map<std::string, int> slot{{"root", 0}};
  std::vector<const AsfBone*> bone_at{nullptr};
  std::vector<Mat3> c(1 + asf.order.size()), c_inv(c.size());
  c[0] = ordered_rotation(asf.root_axis, asf.root_orientation);
  for (int bi : asf.order) {
    slot[asf.bones[bi].name] = static_cast<int>(bone_at.size());
    c[bone_at.size()] = ordered_rotation(asf.bones[bi].axis_order, asf.bones[bi].axis);
    bone_at.push_back(&asf.bones[bi]);
  }
  for (size_t s = 0; s < c.size(); ++s) c_inv[s] = transpose(c[s]);

  bool degrees = asf.degrees;
  std::vector<std::array<double, 6>> values(c.size());
  std::vector<long long> seen(c.size(), -1);
  bool in_frame = false;
  long long frame_no = 0;
  int frame_line = 0;
  std::vector<Vec3> prev_euler(c.size(), Vec3{});

  auto finish_frame = [&] {
    for (size_t s = 0; s < c.size(); ++s) {
      const bool has_dofs = s == 0 ? !asf.root_order.empty() : !bone_at[s]->dofs.empty();
      if (has_dofs && seen[s] != m.frames)
        lines.fail_at(frame_line, "frame " + std::to_string(frame_no) + " has no values for bone '" +
                                      (s == 0 ? std::string("root") : bone_at[s]->name) + "'");
    }
    // Bones without dofs still get channels, so a tiny AMC on a huge ASF could expand without
    // bound; real AMC text is ~8 bytes per value, so 4 values per byte is far beyond any file.
    if (m.values.size() + channels > 4 * amc_text.size() + 100'000)
      lines.fail_at(frame_line, "frame " + std::to_string(frame_no) + ": " + std::to_string(channels) +
                                    " channels per frame expand this file beyond 4 values per byte");
    m.values.resize(m.values.size() + channels);
    double* out = m.frame(m.frames);
    ++m.frames;
    for (size_t s = 0; s < c.size(); ++s) {
      std::array<double, 3> rot{}, trans = asf.root_position;
      const auto& v = values[s];
      if (s == 0) {
        for (size_t k = 0; k < asf.root_order.size(); ++k) {
          const std::string& o = asf.root_order[k];
          (o[0] == 'T' ? trans : rot)[o[1] - 'X'] += v[k];
        }
      } else {
        const AsfBone& b = *bone_at[s];
        for (size_t k = 0; k < b.dofs.size(); ++k) rot[b.dofs[k][1] - 'x'] = v[k];
      }
      std::string order;
      if (s == 0) {
        for (const std::string& o : asf.root_order)
          if (o[0] == 'R') order += o[1];
      } else {
        for (const std::string& d : bone_at[s]->dofs) order += static_cast<char>(std::toupper(d[1]));
      }
      if (!degrees)
        for (double& a : rot) a /= kDegToRad;
      // No dofs: C * I * C^-1 is the identity, zero angles.
      const Vec3 e = order.empty() ? Vec3{} : matrix_to_euler(kZYX, mul(mul(c[s], ordered_rotation(order, rot)), c_inv[s]), prev_euler[s]);
      prev_euler[s] = e;
      if (s == 0) {
        for (int k = 0; k < 3; ++k) *out++ = trans[k];
      }
      for (int k = 0; k < 3; ++k) *out++ = e[k] / kDegToRad;
    }
  };

  std::string_view line;
  while (lines.next(line)) {
    const std::string_view t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (t[0] == ':') {
      if (t.substr(0, 8) == ":RADIANS") degrees = false;
      else if (t.substr(0, 8) == ":DEGREES") degrees = true;
      if (in_frame) lines.fail("keyword " + std::string(t) + " after the first frame");
      continue;
    }
    Tokens tok(t);
    std::string_view first;
    tok.next(first);
    if (auto n = parse_int(first)) {
      std::string_view extra;
      if (tok.next(extra)) lines.fail("unexpected '" + std::string(extra) + "' after frame number " + std::string(first));
      if (*n < 0 || *n > 1'000'000'000) lines.fail("frame number " + std::string(first) + " out of range");
      if (in_frame) {
        finish_frame();
        if (*n != frame_no + 1)
          lines.fail("frame number " + std::to_string(*n) + " does not follow " + std::to_string(frame_no));
      }
      in_frame = true;
      frame_no = *n;
      frame_line = lines.line_no();
      continue;
    }
    if (!in_frame) lines.fail("bone values before the first frame number: '" + std::string(first) + "'");
    auto it = slot.find(std::string(first));
    if (it == slot.end()) lines.fail("unknown bone '" + std::string(first) + "' in frame " + std::to_string(frame_no));
    const int s = it->second;
    if (seen[s] == m.frames) lines.fail("bone '" + std::string(first) + "' given twice in frame " + std::to_string(frame_no));
    seen[s] = m.frames;
    const size_t want = s == 0 ? asf.root_order.size() : bone_at[s]->dofs.size();
    size_t n = 0;
    std::string_view v;
    while (tok.next(v)) {
      auto d = parse_double(v);
      if (!d) lines.fail("bone '" + std::string(first) + "': '" + std::string(v) + "' is not a finite number");
      if (n < want) values[s][n] = *d;
      ++n;
    }
    if (n != want)
      lines.fail("bone '" + std::string(first) + "' has " + std::to_string(n) + " values, its dofs need " + std::to_string(want));
  }
  if (!in_frame) lines.fail("no frames");
  finish_frame();
  return m;
}

Motion parse_asf_amc(const std::string& asf_text, const std::string& asf_name, const std::string& amc_text,
                     const std::string& amc_name) {
  return parse_amc(parse_asf(asf_text, asf_name), amc_text, amc_name);
}

Motion read_asf_amc(const std::string& asf_path, const std::string& amc_path) {
  return parse_asf_amc(read_file(asf_path), asf_path, read_file(amc_path), amc_path);
}

}  // namespace motion
