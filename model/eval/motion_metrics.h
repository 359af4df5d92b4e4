#pragma once
// What a user's engine sees of a motion (evaluation v2), measured from forward kinematics of its
// BVH channels: feet (contact, skating, hover, airborne), smoothness (acceleration, jerk), path
// (speed, straightness, turning), gait (step frequency, left/right phase) and posture over time,
// plus health (non-finite, frozen, exploded). The same code measures generated rollouts and real
// clips, so each figure has a real floor. Definitions: docs/RESULTS.md "Evaluation v2". Torch-free.
#include <map>
#include <string>
#include <vector>

#include "model/data/rotation.h"
#include "model/data/skeleton.h"

namespace motion::eval {

// Every joint and every End Site of a skeleton, world metres, frame by frame.
struct BodyTrack {
  double fps = 30;
  int frames = 0, points = 0;
  std::vector<float> values;  // frames x points x 3
  const float* point(int t, int p) const { return values.data() + (static_cast<size_t>(t) * points + p) * 3; }
};

// Which points of a track are what, found by joint name (mb, daz and ASF spellings).
struct BodyPoints {
  int up_axis = 1;
  int joints = 0;  // points [0, joints) are the skeleton's joints in order; End Sites follow
  int root = 0, left_hip = -1, right_hip = -1, neck = -1;
  int left_shoulder = -1, right_shoulder = -1, left_hand = -1, right_hand = -1;
  std::vector<int> foot[2];        // left, right: the ankle, a toe joint below it, their End Sites
  std::vector<std::string> names;  // of every point; an End Site is "<joint>.end"
};
// Throws InvalidArgument naming the joints it looked for when one is missing.
BodyPoints body_points_for(const Skeleton& skeleton);

// Forward kinematics with End Sites, one frame of BVH channel values at a time.
class BodyKinematics {
 public:
  explicit BodyKinematics(Skeleton skeleton);
  int points() const { return points_; }
  // Appends points x 3 world metres for one frame of skeleton().channel_count() values.
  template <class T> void append(const T* channels, std::vector<float>& out);
  const Skeleton& skeleton() const { return skeleton_; }

 private:
  Skeleton skeleton_;
  int points_ = 0;
  std::vector<double> frame_;
  std::vector<Mat3> rot_;  // reused by every frame: a 5-minute report appends ~300,000
  std::vector<Vec3> pos_;
};
BodyTrack body_track(const Motion& motion);

// Each foot point's ground: a low percentile of its height over real motion (a point's height
// when the foot is planted). `floor` is the lowest of them, the ground plane for hip height.
struct Ground {
  std::vector<double> height;  // per point; 0 for points that are not foot points
  double floor = 0;
};
Ground estimate_ground(const std::vector<BodyTrack>& real, const BodyPoints& points, double percentile = 5);

struct MetricOptions {
  double contact_height = 0.05;  // m above a point's ground ...
  double contact_speed = 0.5;    // ... and slower than this (m/s): in contact
  double path_window_s = 20;     // straightness over windows of this length
  double gait_window_s = 4;      // phase, step frequency and freezing over windows of this length
  double anti_phase_deg = 135;   // a gait window with a left/right phase at least this alternates
  // frozen: a window's mean joint speed relative to the root below ratio x real_joint_speed.
  // Relative to the root, so a body that glides (limbs still, root moving) is frozen too.
  double freeze_ratio = 0.1;
  double real_joint_speed = 0;   // m/s, real mean joint speed relative to the root (0: no freeze check)
  double real_max_extent = 0;    // m, largest real joint distance from the root (0: no explosion check)
  double explode_factor = 2;
  std::vector<double> posture_edges = {0, 4, 10, 20, 60, 300};  // s: posture time windows
};

// Posture over one time window: means of the per-frame values.
struct PostureWindow {
  std::string name;  // "0-4 s", ..., "last 10%"
  double start_s = 0, end_s = 0;
  std::map<std::string, double> values;  // hand_shoulder_m, lean_deg, hip_height_m
};

struct MotionMetrics {
  int frames = 0;                         // frames measured (the finite prefix)
  std::map<std::string, double> scalars;  // every figure by name (kMetricNames); NaN: undefined
  std::vector<PostureWindow> posture;
};
// The scalar names, in report order.
const std::vector<std::string>& metric_names();
MotionMetrics measure(const BodyTrack& track, const BodyPoints& points, const Ground& ground,
                      const MetricOptions& options);

// Per-frame series: posture (hand_shoulder_m, lean_deg, hip_height_m), the lowest foot point's
// height above its ground (foot_m) and the heading (heading_deg, unwrapped), for real ranges and plots.
std::map<std::string, std::vector<float>> frame_series(const BodyTrack& track, const BodyPoints& points,
                                                       const Ground& ground);

// Gait of one window of left and right foot heights (m): step frequency (Hz) and the phase between
// the feet (degrees, 0 = together, 180 = alternating); both NaN when the window shows no gait.
struct Gait {
  double step_hz, phase_deg;
};
Gait window_gait(const std::vector<double>& left, const std::vector<double>& right, double fps);
// Speed of point p relative to point `root` at frame t (m/s; backward difference, forward at
// frame 0): what the freeze check measures, in generated windows and in its real reference.
double body_speed(const BodyTrack& track, int t, int p, int root);

}  // namespace motion::eval
