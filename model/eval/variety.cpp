#include "model/eval/variety.h"

#include <cmath>

namespace motion::eval {
namespace {

int frames_of(double seconds, double fps) { return static_cast<int>(std::lround(seconds * fps)); }

}  // namespace

std::vector<double> crowd_distances(const std::vector<const BodyTrack*>& sessions, const BodyPoints& points,
                                    const Ground& ground, const VarietyOptions& o) {
  std::vector<PoseWindows> queries, pools;
  for (const BodyTrack* t : sessions) {
    const int first = frames_of(o.from_s, t->fps);
    queries.push_back(pose_windows(*t, points, ground, first, std::max(1, frames_of(o.query_stride_s, t->fps)), o.shape));
    pools.push_back(pose_windows(*t, points, ground, first, 1, o.shape));
  }
  std::vector<double> out;
  for (size_t i = 0; i < sessions.size(); ++i)
    for (size_t j = i + 1; j < sessions.size(); ++j)
      out.push_back(median_of(nearest_window_distances(queries[i], pools[j])));
  return out;
}

double self_repeat(const BodyTrack& track, const BodyPoints& points, const Ground& ground, int first, int stride,
                   int separation, const WindowShape& shape, int reach) {
  const PoseWindows q = pose_windows(track, points, ground, first, stride, shape);
  const PoseWindows pool = pose_windows(track, points, ground, first, 1, shape);
  return median_of(nearest_window_distances(q, pool, separation, reach));
}

double novelty(const BodyTrack& track, const BodyPoints& points, const Ground& ground, int first, int stride,
               const PoseWindows& pool, const WindowShape& shape) {
  return median_of(nearest_window_distances(pose_windows(track, points, ground, first, stride, shape), pool));
}

RealVariety real_variety(const std::vector<std::pair<std::string, const BodyTrack*>>& takes,
                         const std::vector<const BodyTrack*>& held_out, const PoseWindows& pool,
                         const BodyPoints& points, const Ground& ground, const VarietyOptions& o, int max_pairs) {
  RealVariety r;
  auto stride = [&](const BodyTrack& t) { return std::max(1, frames_of(o.real_query_stride_s, t.fps)); };
  // Pairs of takes of one group; past max_pairs, every step-th of them (spread over the groups).
  std::vector<std::pair<size_t, size_t>> pairs;
  // A pair's second take must hold windows over a whole stride (o.cover_s of window starts), or
  // its nearest window is only the nearest of a few phases.
  const auto covers = [&](const BodyTrack& t) {
    return t.frames - o.shape.span(t.fps) >= frames_of(o.cover_s, t.fps);
  };
  for (size_t i = 0; i < takes.size(); ++i)
    for (size_t j = i + 1; j < takes.size(); ++j)
      if (takes[i].first == takes[j].first && covers(*takes[j].second)) pairs.emplace_back(i, j);
  const size_t step = pairs.size() > static_cast<size_t>(max_pairs) ? pairs.size() / max_pairs : 1;
  for (size_t k = 0; k < pairs.size() && r.crowd.size() < static_cast<size_t>(max_pairs); k += step) {
    const BodyTrack &a = *takes[pairs[k].first].second, &b = *takes[pairs[k].second].second;
    r.crowd.push_back(median_of(nearest_window_distances(pose_windows(a, points, ground, 0, stride(a), o.shape),
                                                         pose_windows(b, points, ground, 0, 1, o.shape))));
  }
  // A take holds a self-repeat reference when its window starts reach cover_s past the
  // separation (a whole stride of candidates, as for the crowd; shorter, the nearest is only the
  // nearest of a few phases).
  for (double separation : {o.separation_s, 1.0}) {
    std::vector<double> v, reach;
    for (const auto& [group, t] : takes) {
      const int starts = t->frames - o.shape.span(t->fps);
      if (starts < frames_of(separation + o.cover_s, t->fps)) continue;
      v.push_back(self_repeat(*t, points, ground, 0, stride(*t), frames_of(separation, t->fps), o.shape));
      if (std::isfinite(v.back())) reach.push_back(starts / t->fps);
    }
    if (reach.size() >= 3) {
      r.self_repeat = v;
      r.separation_used_s = separation;
      r.reach_s = median_of(reach);
      break;
    }
  }
  for (const BodyTrack* t : held_out) r.novelty.push_back(novelty(*t, points, ground, 0, stride(*t), pool, o.shape));
  return r;
}

}  // namespace motion::eval
