// Root motion and output axes (OutputSpace) through real gRPC channels: an in-place session's
// root stays at the origin facing its facing axis, and its root motion, integrated as an engine
// does in the header's axes and unit, retraces the world session of the same seed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "client/bvh_text.h"
#include "model/data/bvh.h"
#include "model/data/kinematics.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

constexpr int kFrames = 1801;  // 60 s at the model's 30 fps, after the seed frame
constexpr double kDeg = 180 / kPi;

// The frames of a stream as a Motion on the header's skeleton (in the header's unit).
Motion as_motion(const StreamResult& r) {
  std::vector<float> values;
  for (const auto& f : r.frames) values.insert(values.end(), f.values().begin(), f.values().end());
  const auto& sk = r.header.skeleton();
  return parse_bvh(client::bvh_text(sk.bvh_hierarchy(), sk.channel_names_size(), values,
                                    r.header.model_fps()),
                   "stream.bvh", sk.unit_metres());
}

v1::OpenSession world_open(int frames) {
  v1::OpenSession open;
  open.set_rng_seed(7);
  open.set_max_frames(frames);
  return open;
}

// Unreal's axes (z up, facing +x) in metres, so nothing of the model's space carries over.
v1::OpenSession in_place_open(int frames) {
  v1::OpenSession open = world_open(frames);
  auto* o = open.mutable_output();
  o->set_root_motion(v1::ROOT_MOTION_MODE_IN_PLACE);
  o->set_up_axis(v1::AXIS_POSITIVE_Z);
  o->set_facing_axis(v1::AXIS_POSITIVE_X);
  o->set_unit(v1::LENGTH_UNIT_METRES);
  return open;
}

// The model's space (y up, facing +z, right-handed) -> z up, facing +x: z -> x, x -> y, y -> z.
Vec3 to_z_up_x_facing(const Vec3& p) { return {p[2], p[0], p[1]}; }

double wrapped_degrees(double radians) { return std::remainder(radians, 2 * kPi) * kDeg; }

// A rotation about z by `h`, applied to v.
Vec3 about_z(double h, const Vec3& v) {
  return {std::cos(h) * v[0] - std::sin(h) * v[1], std::sin(h) * v[0] + std::cos(h) * v[1], v[2]};
}

TEST(RootMotion, InPlaceRootMotionIntegratedRetracesTheWorldSessionOverSixtySeconds) {
  TestServer t;
  // One after the other, each alone in its batch: the same arithmetic, the same poses.
  const StreamResult world = run_stream(t.channel(), world_open(kFrames));
  const StreamResult local = run_stream(t.channel(), in_place_open(kFrames));
  ASSERT_TRUE(world.status.ok()) << world.status.error_message();
  ASSERT_TRUE(local.status.ok()) << local.status.error_message();
  ASSERT_EQ(world.frames.size(), static_cast<size_t>(kFrames));
  ASSERT_EQ(local.frames.size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(local.header.output().up_axis(), v1::AXIS_POSITIVE_Z);
  EXPECT_EQ(local.header.output().facing_axis(), v1::AXIS_POSITIVE_X);
  EXPECT_EQ(local.header.output().unit(), v1::LENGTH_UNIT_METRES);
  EXPECT_EQ(local.header.skeleton().unit_metres(), 1.0);
  EXPECT_FALSE(world.frames[5].has_root_motion());

  const Motion w = as_motion(world), l = as_motion(local);
  const double wu = w.skeleton.unit_metres;
  std::vector<Mat3> wr, lr;
  std::vector<Vec3> wp, lp;
  // The engine's character: placed where the world session starts, then moved by root motion.
  forward_kinematics(w.skeleton, w.frame(0), wr, wp);
  Vec3 position = to_z_up_x_facing({wp[0][0] * wu, 0, wp[0][2] * wu});
  double heading = root_heading(wr[0]);
  double worst_path = 0, worst_heading = 0, worst_joint = 0, worst_origin = 0, worst_facing = 0;
  double distance = 0;
  for (int k = 0; k < kFrames; ++k) {
    const v1::RootMotion& m = local.frames[k].root_motion();
    ASSERT_EQ(m.dt() == 0, k == 0) << "frame " << k;
    EXPECT_EQ(m.velocity_z(), 0) << "ground velocity has no up component";
    const Vec3 step = about_z(heading, {m.velocity_x() * m.dt(), m.velocity_y() * m.dt(), 0});
    position = {position[0] + step[0], position[1] + step[1], 0};
    distance += std::hypot(step[0], step[1]);
    heading += m.turn_rate() * m.dt();

    forward_kinematics(w.skeleton, w.frame(k), wr, wp);
    forward_kinematics(l.skeleton, l.frame(k), lr, lp);
    const Vec3 root = to_z_up_x_facing({wp[0][0] * wu, 0, wp[0][2] * wu});
    worst_path = std::max(worst_path, std::hypot(position[0] - root[0], position[1] - root[1]));
    worst_heading = std::max(worst_heading, std::abs(wrapped_degrees(heading - root_heading(wr[0]))));
    // The in-place root: above the origin, its forward (the model's local z, now +x) along +x.
    worst_origin = std::max(worst_origin, std::hypot(lp[0][0], lp[0][1]));
    const Vec3 forward = apply(lr[0], {1, 0, 0});
    worst_facing = std::max(worst_facing, std::abs(std::atan2(forward[1], forward[0]) * kDeg));
    // The whole pose, placed by the integrated root, is the world pose.
    for (size_t j = 0; j < wp.size(); ++j) {
      const Vec3 placed = about_z(heading, lp[j]);
      const Vec3 expected = to_z_up_x_facing({wp[j][0] * wu, wp[j][1] * wu, wp[j][2] * wu});
      worst_joint = std::max(worst_joint, std::hypot(placed[0] + position[0] - expected[0],
                                                     placed[1] + position[1] - expected[1],
                                                     placed[2] - expected[2]));
    }
  }
  std::printf("over %.1f m: path %.2g m, heading %.2g deg, joints %.2g m, root off origin %.2g m, "
              "off facing %.2g deg\n", distance, worst_path, worst_heading, worst_joint, worst_origin,
              worst_facing);
  EXPECT_GT(distance, 20.0) << "the character should travel over 60 s";
  EXPECT_LT(worst_path, 0.01) << "metres";
  EXPECT_LT(worst_heading, 1.0) << "degrees";
  EXPECT_LT(worst_origin, 1e-4) << "metres";
  EXPECT_LT(worst_facing, 0.01) << "degrees";
  EXPECT_LT(worst_joint, 0.01) << "metres";
}

TEST(RootMotion, WorldSessionsInOtherAxesAndUnitsAreTheSamePoses) {
  TestServer t;
  const StreamResult world = run_stream(t.channel(), world_open(60));
  v1::OpenSession open = world_open(60);
  open.mutable_output()->set_up_axis(v1::AXIS_POSITIVE_Z);  // facing -y (Blender's), centimetres
  const StreamResult blender = run_stream(t.channel(), open);
  ASSERT_TRUE(blender.status.ok()) << blender.status.error_message();
  EXPECT_EQ(world.header.output().root_motion(), v1::ROOT_MOTION_MODE_WORLD);
  EXPECT_EQ(world.header.output().up_axis(), v1::AXIS_POSITIVE_Y);
  EXPECT_EQ(world.header.output().facing_axis(), v1::AXIS_POSITIVE_Z);
  EXPECT_EQ(world.header.output().unit(), v1::LENGTH_UNIT_CENTIMETRES);
  EXPECT_EQ(blender.header.output().facing_axis(), v1::AXIS_NEGATIVE_Y);
  EXPECT_FALSE(blender.frames[3].has_root_motion());
  const Motion w = as_motion(world), b = as_motion(blender);
  std::vector<Mat3> wr, br;
  std::vector<Vec3> wp, bp;
  double worst = 0;
  for (int k = 0; k < w.frames; ++k) {
    forward_kinematics(w.skeleton, w.frame(k), wr, wp);
    forward_kinematics(b.skeleton, b.frame(k), br, bp);
    // y up, facing +z -> z up, facing -y: x stays, y -> z, z -> -y.
    for (size_t j = 0; j < wp.size(); ++j)
      worst = std::max(worst, std::hypot(bp[j][0] - wp[j][0], bp[j][1] + wp[j][2], bp[j][2] - wp[j][1]));
  }
  EXPECT_LT(worst, 1e-3) << "centimetres";
  // The rest pose stands up in the new axes: the head is above the hips along +z.
  const int head = b.skeleton.find("head");
  ASSERT_GE(head, 0);
  std::vector<double> zero(b.skeleton.channel_count(), 0.0);
  forward_kinematics(b.skeleton, zero.data(), br, bp);
  EXPECT_GT(bp[head][2] - bp[0][2], 40);
}

}  // namespace
}  // namespace motion::test
