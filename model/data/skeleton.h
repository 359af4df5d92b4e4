#pragma once
// A skeleton and a motion on it, as BVH and ASF/AMC both describe them.
#include <array>
#include <string>
#include <vector>

namespace motion {

enum class Channel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };
const char* channel_name(Channel c);  // "Xposition", ... as BVH spells it
inline bool is_rotation(Channel c) { return c >= Channel::kXrotation; }
inline int channel_axis(Channel c) { return static_cast<int>(c) % 3; }  // 0 x, 1 y, 2 z

struct Joint {
  std::string name;
  int parent = -1;                        // index into Skeleton::joints, -1 for the root
  std::array<double, 3> offset{};         // from the parent, in file units
  std::vector<Channel> channels;          // in file order
  bool has_end_site = false;              // BVH "End Site" child
  std::array<double, 3> end_site{};       // its offset
};

struct Skeleton {
  std::vector<Joint> joints;              // parents precede children
  double unit_metres = 0.01;              // metres per file unit (offsets and translations)

  int channel_count() const;
  int channel_offset(int joint) const;    // index of the joint's first channel in a frame
  int find(const std::string& name) const;  // -1 when absent
  std::vector<std::string> channel_names() const;  // "Hips.Xposition", ...
};

// Frames of channel values in the skeleton's channel order: translations in file units,
// rotations in degrees, as BVH stores them.
struct Motion {
  Skeleton skeleton;
  double frame_time = 1.0 / 120;          // seconds
  int frames = 0;
  std::vector<double> values;             // frames * skeleton.channel_count()

  const double* frame(int f) const { return values.data() + static_cast<size_t>(f) * skeleton.channel_count(); }
  double* frame(int f) { return values.data() + static_cast<size_t>(f) * skeleton.channel_count(); }
  double fps() const { return 1.0 / frame_time; }
};

// Same joints (names, parents) and channels; offsets may differ (another subject).
bool same_layout(const Skeleton& a, const Skeleton& b);

}  // namespace motion
