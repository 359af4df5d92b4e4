#pragma once
// Model v3's variety figures from nearest-window distances (window_distance.h), per label, for
// generated rollouts and their real references (docs/RESULTS.md "Variety"):
// - crowd: sessions started at one pose with different rng seeds, against each other from
//   `from_s` on; real: pairs of takes of one group (a CMU subject, a Bandai-Namco style);
// - self-repeat: a track against itself, windows at least `separation` apart (no loop); real:
//   cycle-to-cycle within a take. A generated track is searched only as far as the real takes
//   reach (their median span of window starts): the nearest of a 5-minute rollout's 9,000
//   windows is nearer than the nearest of a 4 s take's few dozen for any varied motion, loop or
//   not (docs/RESULTS.md "Variety");
// - novelty: a window against the nearest training window; real: held-out clips.
// Each figure is a median over a track's (or a pair's) query windows. Torch-free.
#include <string>
#include <vector>

#include "model/eval/window_distance.h"

namespace motion::eval {

struct VarietyOptions {
  double from_s = 10;             // generated windows from here on (past the seed's influence)
  double query_stride_s = 1;      // between generated query windows
  double real_query_stride_s = 0.2;  // between real query windows (real takes are short)
  double separation_s = 2;        // self-repeat: the nearest window at least this far away
  // A real take searched for a crowd reference holds this many seconds of window starts; for a
  // self-repeat reference, this many beyond the separation.
  double cover_s = 1;
  WindowShape shape;
};

// Per pair (i < j) of sessions: the median distance from i's windows to their nearest in j's.
std::vector<double> crowd_distances(const std::vector<const BodyTrack*>& sessions, const BodyPoints& points,
                                    const Ground& ground, const VarietyOptions& o);
// Median distance of a track's windows (from `first` frame, every `stride`) to their nearest
// window at least `separation` (and, when >= 0, at most `reach`) frames away in the same track;
// NaN when the track is too short.
double self_repeat(const BodyTrack& track, const BodyPoints& points, const Ground& ground, int first, int stride,
                   int separation, const WindowShape& shape, int reach = -1);
// Median distance of a track's windows to their nearest window of `pool`.
double novelty(const BodyTrack& track, const BodyPoints& points, const Ground& ground, int first, int stride,
               const PoseWindows& pool, const WindowShape& shape);

// The real reference of one label. `takes` are all its takes with their group; `held_out` its
// validation and test takes; `pool` the training windows. Self-repeat uses `separation_s`, or 1 s
// when fewer than 3 takes hold it and cover_s beyond; `separation_used_s` says which (0: none held
// it), `reach_s` the median span of window starts of the takes that held it.
struct RealVariety {
  std::vector<double> crowd, self_repeat, novelty;  // per pair of same-group takes, per take, per held-out take
  double separation_used_s = 0, reach_s = 0;
};
RealVariety real_variety(const std::vector<std::pair<std::string, const BodyTrack*>>& takes,
                         const std::vector<const BodyTrack*>& held_out, const PoseWindows& pool,
                         const BodyPoints& points, const Ground& ground, const VarietyOptions& o,
                         int max_pairs = 300);

}  // namespace motion::eval
