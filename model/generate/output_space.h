#pragma once
// The output's axes, unit and root handling (what game engines import): the generator works in
// the model's own space (y up, facing +z, the skeleton's file unit, the root's whole world
// motion in the pose); an OutputTransform rewrites each frame into the space a client asked
// for and, in place, extracts the root's ground motion the way Unity and Unreal do.
#include <array>
#include <optional>
#include <vector>

#include "model/data/rotation.h"
#include "model/data/skeleton.h"
#include "model/generate/generator.h"
#include "model/generate/retarget.h"

namespace motion {

enum class RootMode { kWorld, kInPlace };
// A signed coordinate axis: 0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z.
enum class AxisDir { kPosX, kNegX, kPosY, kNegY, kPosZ, kNegZ };
Vec3 axis_vector(AxisDir axis);

struct OutputSpace {
  RootMode root = RootMode::kWorld;
  AxisDir up = AxisDir::kPosY;
  AxisDir facing = AxisDir::kPosZ;
  // Metres per output length unit; 0 = the format's own (file unit for channels, metres for
  // positions).
  double unit_metres = 0;
  // The client's rig (retarget.h), empty: the model's skeleton. Retargeting comes first; the
  // axes, unit and root motion then apply to the rig.
  RigSpec rig;
  // True when frames come out exactly as the generator makes them.
  bool is_default() const {
    return root == RootMode::kWorld && up == AxisDir::kPosY && facing == AxisDir::kPosZ &&
           unit_metres == 0 && rig.empty();
  }
};

// The root's motion since the frame before (in the output's axes and unit): ground velocity in
// the character's frame at that frame, turn rate about up (radians per second, right-handed),
// and the seconds it spans. An engine applies P += rotate(up, H) * velocity * dt, then
// H += turn_rate * dt.
struct RootMotion {
  Vec3 velocity{};
  double turn_rate = 0;
  double dt = 0;
};
// `first` then `second` as one motion (a dropped frame folded into the next one sent).
RootMotion compose(const RootMotion& first, const RootMotion& second, const Vec3& up);

// The rotation taking the model's axes (y up, facing +z) to `up` and `facing`; throws
// InvalidArgument when facing is not perpendicular to up.
Mat3 output_basis(AxisDir up, AxisDir facing);
// A point given in `space`'s axes and unit (for a client of `format`) on the model's ground: x and
// z in metres along the model's axes (the up component dropped).
std::array<double, 2> model_ground_metres(const OutputSpace& space, OutputFormat format, double model_unit_metres,
                                          const Vec3& point);
// The root's heading in the model's space: the yaw about y of its local z axis (features.h).
double root_heading(const Mat3& root_rotation);

// One session's frame rewriting. Stateful (the heading of the frame before, each joint's Euler
// angles for continuity): one per session, used on one thread at a time.
class OutputTransform {
 public:
  // `skeleton` is the model's, `format` the one the client gets (channels or positions; the
  // generator then makes channels), `fps` the model's frame rate. Throws InvalidArgument for a
  // space it cannot make, a rig among them (retarget.h).
  OutputTransform(const Skeleton& skeleton, OutputFormat format, const OutputSpace& space, double fps);
  // The retargeting onto the client's rig, nullptr without one.
  const Retarget* retarget() const { return retarget_ ? &*retarget_ : nullptr; }
  // The skeleton (the rig, when retargeting) in the output's axes and unit (what the header and
  // BVH text carry).
  const Skeleton& skeleton() const { return out_skeleton_; }
  const OutputSpace& space() const { return space_; }
  double unit_metres() const { return out_unit_; }
  // Rewrites one frame of the model's channel values into the output format and space;
  // `restart` (the first frame, a reseed's) starts the root motion afresh (dt 0). `motion`
  // receives the in-place root motion (left untouched in world mode).
  void apply(std::vector<float>& values, bool restart, RootMotion& motion);

 private:
  void in_place(std::vector<double>& channels, bool restart, RootMotion& motion);
  void to_output_axes(std::vector<double>& channels);
  void write_positions(const std::vector<double>& channels, std::vector<float>& values);

  std::optional<Retarget> retarget_;
  const Skeleton skeleton_;  // the rig's, when retargeting
  const OutputFormat format_;
  const OutputSpace space_;
  const double fps_;
  Mat3 basis_;           // model axes -> output axes
  double scale_ = 1;     // model file units -> output units (channels)
  double out_unit_ = 0;  // metres per output unit
  Skeleton out_skeleton_;
  // State of the frame before: the root's heading (unwrapped) and ground position, model space.
  bool started_ = false;
  double heading_ = 0;
  Vec3 ground_{};
  Vec3 root_euler_{};        // the in-place root's last Euler angles, model space (radians)
  std::vector<Vec3> euler_;  // each joint's last output Euler angles (radians)
  // Per-frame buffers, kept so a frame allocates nothing once they have grown.
  std::vector<double> channels_, rig_channels_;
  std::vector<Mat3> rot_;
  std::vector<Vec3> pos_;
};

}  // namespace motion
