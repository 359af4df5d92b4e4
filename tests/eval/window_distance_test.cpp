// Model v3's nearest-window distances on constructed motion with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "model/eval/variety.h"
#include "model/eval/window_distance.h"

namespace motion::eval {
namespace {

// Three points (pelvis, left hip, right hip) and a foot, y up, 30 fps.
BodyPoints points() {
  BodyPoints bp;
  bp.joints = 4;
  bp.root = 0, bp.left_hip = 1, bp.right_hip = 2;
  bp.names = {"root", "lhip", "rhip", "foot"};
  return bp;
}
const Ground kGround{std::vector<double>(4, 0.0), 0.0};

// A body walking along its facing at 1 m/s from (x0, z0), facing `heading` (radians), its foot
// swinging with `period` frames and height offset `lift(t)`.
BodyTrack walk(int frames, double x0, double z0, double heading, int period,
               const std::function<double(int)>& lift = [](int) { return 0.0; }) {
  BodyTrack tr{30, frames, 4, {}};
  const double fx = std::sin(heading), fz = std::cos(heading);  // forward
  const double sx = fz, sz = -fx;                               // to the side
  for (int t = 0; t < frames; ++t) {
    const double d = t / 30.0, swing = 0.3 * std::sin(2 * M_PI * t / period);
    const double px = x0 + fx * d, pz = z0 + fz * d;
    const double p[4][3] = {{px, 0.9, pz},
                            {px - 0.1 * sx, 0.9, pz - 0.1 * sz},
                            {px + 0.1 * sx, 0.9, pz + 0.1 * sz},
                            {px + fx * swing, 0.1 + lift(t), pz + fz * swing}};
    for (const auto& q : p) tr.values.insert(tr.values.end(), q, q + 3);
  }
  return tr;
}

TEST(WindowDistance, IsBlindToWhereTheBodyStandsAndWhichWayItFaces) {
  const BodyTrack a = walk(120, 0, 0, 0, 30), b = walk(120, 5, -3, 2.0, 30);
  const auto d = nearest_window_distances(pose_windows(a, points(), kGround, 0, 6), pose_windows(b, points(), kGround, 0, 1));
  ASSERT_FALSE(d.empty());
  for (double x : d) EXPECT_LT(x, 1e-5);
}

TEST(WindowDistance, MeasuresAHeightOffsetAsItsRmsOverCoordinates) {
  // The foot 40 mm higher throughout: one coordinate of four points' three differs by 0.04 m.
  const BodyTrack a = walk(120, 0, 0, 0, 30), b = walk(120, 0, 0, 0, 30, [](int) { return 0.04; });
  const auto d = nearest_window_distances(pose_windows(a, points(), kGround, 0, 6), pose_windows(b, points(), kGround, 0, 1));
  EXPECT_NEAR(median_of(d), 0.04 / std::sqrt(12.0), 1e-4);
}

TEST(WindowDistance, AnExactLoopRepeatsItselfAndAVaryingOneDoesNot) {
  const WindowShape shape;
  // Period 30 frames, 10 s: every window has an exact twin a cycle away.
  EXPECT_LT(self_repeat(walk(300, 0, 0, 0, 30), points(), kGround, 0, 6, 60, shape), 1e-5);
  // Each cycle lifts the foot by a different amount (0, 30, 60, ... mm, wrapping every 8 cycles):
  // the nearest window at least 2 s (two cycles) away differs.
  const BodyTrack varied = walk(300, 0, 0, 0, 30, [](int t) { return 0.03 * ((t / 30) % 8); });
  EXPECT_GT(self_repeat(varied, points(), kGround, 0, 6, 60, shape), 0.005);
  // Without the separation the window finds itself.
  EXPECT_LT(self_repeat(varied, points(), kGround, 0, 6, 0, shape), 1e-5);
  // Over 20 s its cycles repeat every 8 s: a search reaching 3 s does not see that repeat, one
  // reaching 9 s does, and the exact loop repeats within any reach past its period.
  const BodyTrack longer = walk(600, 0, 0, 0, 30, [](int t) { return 0.03 * ((t / 30) % 8); });
  EXPECT_GT(self_repeat(longer, points(), kGround, 0, 6, 60, shape, 90), 0.005);
  EXPECT_LT(self_repeat(longer, points(), kGround, 0, 6, 60, shape, 270), 1e-5);
  EXPECT_LT(self_repeat(walk(300, 0, 0, 0, 30), points(), kGround, 0, 6, 60, shape, 90), 1e-5);
}

TEST(WindowDistance, ASeparationLongerThanTheTrackLeavesNothingToCompare) {
  EXPECT_TRUE(std::isnan(self_repeat(walk(60, 0, 0, 0, 30), points(), kGround, 0, 6, 60, WindowShape{})));
}

TEST(Variety, ClonesMakeACrowdOfZeroAndDifferentGaitsDoNot) {
  const BodyTrack a = walk(600, 0, 0, 0, 30), b = walk(600, 3, 1, 1.0, 30), c = walk(600, 0, 0, 0, 24);
  VarietyOptions o;
  const auto clones = crowd_distances({&a, &b}, points(), kGround, o);
  ASSERT_EQ(clones.size(), 1u);
  EXPECT_LT(clones[0], 1e-5);
  const auto mixed = crowd_distances({&a, &b, &c}, points(), kGround, o);
  ASSERT_EQ(mixed.size(), 3u);  // pairs (a, b), (a, c), (b, c)
  EXPECT_LT(mixed[0], 1e-5);
  EXPECT_GT(mixed[1], 0.01);
  EXPECT_GT(mixed[2], 0.01);
}

TEST(Variety, TheRealReferenceFallsBackToAShorterSeparationForShortTakes) {
  // Three takes of 3.5 s (2.5 s of 1 s window starts): a stride of candidates 2 s away does not
  // fit, 1 s away does.
  const BodyTrack t1 = walk(105, 0, 0, 0, 30), t2 = walk(105, 0, 0, 0, 30, [](int t) { return 0.001 * t; }),
                  t3 = walk(105, 0, 0, 0, 28);
  const PoseWindows pool = pose_windows(t1, points(), kGround, 0, 1);
  const RealVariety r = real_variety({{"s1", &t1}, {"s1", &t2}, {"s2", &t3}}, {&t3}, pool, points(), kGround, VarietyOptions{});
  EXPECT_EQ(r.separation_used_s, 1.0);
  EXPECT_NEAR(r.reach_s, 2.5, 1e-9);  // a generated track is searched this far (variety.h)
  EXPECT_EQ(r.self_repeat.size(), 3u);
  EXPECT_EQ(r.crowd.size(), 1u);  // only s1 has two takes
  ASSERT_EQ(r.novelty.size(), 1u);
  EXPECT_GT(r.novelty[0], 0.001);  // another gait than the pool's
  // Takes of 2.5 s hold neither (Bandai-Namco runs: only a few phases 1 s away): no reference.
  const BodyTrack s1 = walk(75, 0, 0, 0, 30), s2 = walk(75, 0, 0, 0, 28), s3 = walk(75, 0, 0, 0, 26);
  const RealVariety none = real_variety({{"a", &s1}, {"b", &s2}, {"c", &s3}}, {}, pool, points(), kGround, VarietyOptions{});
  EXPECT_EQ(none.separation_used_s, 0.0);
  EXPECT_TRUE(none.self_repeat.empty());
}

}  // namespace
}  // namespace motion::eval
