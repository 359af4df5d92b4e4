#include <charconv>
#include <fstream>

#include "model/data/bvh.h"
#include "model/data/error.h"

namespace motion {
namespace {

// Shortest form of `v` with `precision` significant digits (std::to_chars, locale-free).
void put(std::string& out, double v, int precision) {
  char buf[40];
  auto r = std::to_chars(buf, buf + sizeof buf, v == 0 ? 0.0 : v, std::chars_format::general, precision);
  out.append(buf, r.ptr);
}

void put_offset(std::string& out, const std::string& pad, const std::array<double, 3>& o) {
  out += pad + "OFFSET";
  for (double v : o) {
    out += ' ';
    put(out, v, 9);
  }
  out += '\n';
}

void write_joint(const Skeleton& sk, int j, int depth, std::string& out) {
  const Joint& joint = sk.joints[j];
  const std::string pad(depth, '\t');
  out += pad + (joint.parent < 0 ? "ROOT " : "JOINT ") + joint.name + "\n" + pad + "{\n";
  put_offset(out, pad + '\t', joint.offset);
  out += pad + "\tCHANNELS " + std::to_string(joint.channels.size());
  for (Channel c : joint.channels) out += std::string(" ") + channel_name(c);
  out += "\n";
  for (size_t c = 0; c < sk.joints.size(); ++c)
    if (sk.joints[c].parent == j) write_joint(sk, static_cast<int>(c), depth + 1, out);
  if (joint.has_end_site) {
    out += pad + "\tEnd Site\n" + pad + "\t{\n";
    put_offset(out, pad + "\t\t", joint.end_site);
    out += pad + "\t}\n";
  }
  out += pad + "}\n";
}

}  // namespace

std::string bvh_hierarchy(const Skeleton& skeleton) {
  if (skeleton.joints.empty()) throw InvalidArgument("cannot write a skeleton without joints");
  std::string out = "HIERARCHY\n";
  write_joint(skeleton, 0, 0, out);
  return out;
}

std::string write_bvh(const Motion& motion, int precision) {
  if (precision < 1 || precision > 17) throw InvalidArgument("BVH precision must be 1..17 digits");
  std::string out = bvh_hierarchy(motion.skeleton);
  out += "MOTION\nFrames: " + std::to_string(motion.frames) + "\nFrame Time: ";
  put(out, motion.frame_time, 17);
  out += '\n';
  const int channels = motion.skeleton.channel_count();
  out.reserve(out.size() + static_cast<size_t>(motion.frames) * channels * (precision + 3));
  for (int f = 0; f < motion.frames; ++f) {
    const double* v = motion.frame(f);
    for (int c = 0; c < channels; ++c) {
      if (c) out += ' ';
      put(out, v[c], precision);
    }
    out += '\n';
  }
  return out;
}

void write_bvh_file(const Motion& motion, const std::string& path, int precision) {
  const std::string text = write_bvh(motion, precision);
  std::ofstream out(path, std::ios::binary);
  if (!out || !out.write(text.data(), static_cast<std::streamsize>(text.size())))
    throw InvalidArgument(path + ": cannot write file");
}

}  // namespace motion
