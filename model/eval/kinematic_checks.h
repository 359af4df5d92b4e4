#pragma once
// Classifier-free checks of motion: per-joint speed and acceleration distributions against
// real motion, foot skating, and long-horizon stability. Inputs are world joint positions in
// metres (PositionClip) at a known fps.
#include <deque>
#include <string>
#include <vector>

#include "model/eval/pose_windows.h"

namespace motion::eval {

// Which joints are the feet and which axis is up (for contact and skating).
struct FootJoints {
  std::vector<int> feet;  // e.g. LeftToeBase, RightToeBase
  int up_axis = 1;
};

// Per-joint samples of speed |dp/dt| (m/s) and acceleration |d2p/dt2| (m/s^2) pooled over clips.
struct MotionSamples {
  std::vector<std::vector<float>> speed, acceleration;  // [joint][sample]
  std::vector<float> foot_height;                        // every foot joint, every frame (m)
};
MotionSamples motion_samples(const std::vector<PositionClip>& clips, double fps, const FootJoints& feet);

// 1-D Wasserstein-1 distance between two empirical distributions (exact: the mean absolute
// difference of quantile functions on the merged grid). 0 when either is empty.
double wasserstein1(std::vector<float> a, std::vector<float> b);

struct DistributionDistance {
  double speed = 0;         // mean over joints of W1 of speed, m/s
  double acceleration = 0;  // mean over joints of W1 of acceleration, m/s^2
  double mean_speed = 0;    // mean joint speed of the candidate, m/s (reference: real)
};
DistributionDistance distribution_distance(const MotionSamples& candidate, const MotionSamples& real);

// Foot skating: horizontal speed of a foot joint while it is in ground contact, i.e. within
// `contact_height` metres above `floor` (the floor is estimated from real data, see floor_height).
struct Skating {
  double contact_speed = 0;     // mean horizontal foot speed over contact frames, m/s
  double contact_fraction = 0;  // share of foot-frames in contact
};
Skating foot_skating(const std::vector<PositionClip>& clips, double fps, const FootJoints& feet,
                     double floor, double contact_height);
// The 2nd percentile of real foot heights: robust to a few frames of a toe dipping below.
double floor_height(const MotionSamples& real);

// Long-horizon stability of one rollout, accumulated frame by frame (10,000 frames and more
// need not be held in memory).
struct StabilityLimits {
  double real_mean_speed = 0;  // mean joint speed of real motion, m/s
  double real_max_extent = 0;  // largest joint distance from the root in real motion, m
  double frozen_ratio = 0.1;   // frozen: speed over the last window < ratio * real mean speed
  double explode_factor = 2;   // exploded: a joint farther than factor * real max extent from the root
  int tail_frames = 1000;      // the window at the end judged for freezing
};
class StabilityTracker {
 public:
  StabilityTracker(const StabilityLimits& limits, int joints, double fps);
  void add(const float* pose);  // joints x 3, world metres
  struct Result {
    int frames = 0;
    bool non_finite = false;
    int first_non_finite = -1;
    bool exploded = false;
    int first_explosion = -1;
    double max_extent = 0;     // m
    double tail_speed = 0;     // mean joint speed over the last tail_frames, m/s
    bool frozen = false;
  };
  Result result() const;

 private:
  StabilityLimits limits_;
  int joints_;
  double fps_;
  Result r_;
  std::vector<float> last_;
  std::deque<double> tail_speeds_;  // ring of per-frame mean joint speeds
};

}  // namespace motion::eval
