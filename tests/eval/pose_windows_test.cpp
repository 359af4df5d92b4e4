#include "model/eval/pose_windows.h"

#include <cmath>

#include <gtest/gtest.h>

#include "model/data/error.h"

namespace motion::eval {
namespace {

// Three joints (root, left hip, right hip) walking along a heading `yaw` about y.
PositionClip walker(int frames, double yaw, double x0, double z0) {
  PositionClip c{"t", "walk", frames, 3, {}};
  const double fx = std::sin(yaw), fz = std::cos(yaw);  // forward
  const double lx = fz, lz = -fx;                       // left, perpendicular in the ground plane
  for (int f = 0; f < frames; ++f) {
    const double rx = x0 + 0.05 * f * fx, rz = z0 + 0.05 * f * fz;
    const float pose[9] = {float(rx), 1.0f, float(rz), float(rx + 0.1 * lx), 0.9f, float(rz + 0.1 * lz),
                           float(rx - 0.1 * lx), 0.9f, float(rz - 0.1 * lz)};
    c.values.insert(c.values.end(), pose, pose + 9);
  }
  return c;
}

TEST(PoseWindows, InvariantToStartPositionAndHeading) {
  const WindowFrame frame{0, 1, 2, 1};
  WindowSet a, b;
  a.length = b.length = 8;
  append_window(walker(20, 0.3, 0, 0), 2, frame, 0, a);
  append_window(walker(20, 2.1, 5, -3), 2, frame, 0, b);
  ASSERT_EQ(a.values.size(), b.values.size());
  for (size_t i = 0; i < a.values.size(); ++i) EXPECT_NEAR(a.values[i], b.values[i], 1e-5) << i;
  // First root at the origin; the hip line along +x.
  EXPECT_NEAR(a.values[0], 0, 1e-6);
  EXPECT_NEAR(a.values[2], 0, 1e-6);
  EXPECT_NEAR(a.values[5], 0, 1e-6);  // left hip z
  EXPECT_GT(a.values[3], 0);          // left hip x
}

TEST(PoseWindows, PadsShortClipsWithTheLastPose) {
  const WindowFrame frame{0, 1, 2, 1};
  WindowSet w;
  w.length = 10;
  append_window(walker(4, 0, 0, 0), 0, frame, 1, w);
  ASSERT_EQ(w.count(), 1);
  for (int t = 4; t < 10; ++t)
    for (int k = 0; k < 9; ++k) EXPECT_EQ(w.window(0)[t * 9 + k], w.window(0)[3 * 9 + k]);
}

TEST(PoseWindows, Starts) {
  EXPECT_EQ(window_starts(10, 32, 8), std::vector<int>{0});
  EXPECT_EQ(window_starts(40, 32, 4), (std::vector<int>{0, 4, 8}));
  EXPECT_TRUE(window_starts(0, 32, 4).empty());
  EXPECT_THROW(window_starts(10, 0, 4), InvalidArgument);
}

TEST(PoseWindows, RejectsBadStart) {
  WindowSet w;
  w.length = 4;
  EXPECT_THROW(append_window(walker(4, 0, 0, 0), 4, WindowFrame{0, 1, 2, 1}, 0, w), InvalidArgument);
}

}  // namespace
}  // namespace motion::eval
