#pragma once
// Nearest-window distances between motions (model v3's variety bars; docs/RESULTS.md "Variety"):
// a 1 s window is 6 samples 0.2 s apart of every joint's position relative to the window's first
// pelvis position, rotated into that frame's facing, heights above the ground. Two windows are
// as far apart as the RMS over those coordinates (metres). The same code measures generated
// rollouts and real clips, so each figure has a real reference. Torch-free.
#include <vector>

#include "model/eval/motion_metrics.h"

namespace motion::eval {

struct WindowShape {
  int samples = 6;
  double spacing_s = 0.2;
  int span(double fps) const;  // frames from a window's first sample to its last
};

// The windows of one track that start at first, first + stride, ... (while they fit).
struct PoseWindows {
  int dim = 0;                // samples x joints x 3
  std::vector<int> start;     // frame of each window's first sample
  std::vector<float> values;  // count x dim
  int count() const { return static_cast<int>(start.size()); }
  const float* window(int i) const { return values.data() + static_cast<size_t>(i) * dim; }
  void append(const PoseWindows& other);  // same dim; `start` keeps the other's frames
};
PoseWindows pose_windows(const BodyTrack& track, const BodyPoints& points, const Ground& ground, int first,
                         int stride, const WindowShape& shape = {});

// For each query window, the distance to its nearest window in `pool` (RMS over coordinates, m).
// With `separation` >= 0 the two are windows of one track and pool windows whose start is less
// than `separation` frames from the query's are skipped (a window's own repeat, not itself);
// a query with no pool window left gets NaN. With `reach` >= 0, so are those starting more than
// `reach` frames from the query's (a search as far as a real take reaches: variety.h).
std::vector<double> nearest_window_distances(const PoseWindows& queries, const PoseWindows& pool,
                                             int separation = -1, int reach = -1);

double median_of(std::vector<double> values);  // NaNs left out; NaN when none is finite

}  // namespace motion::eval
