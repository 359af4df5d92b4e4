// Root motion and output axes (OutputSpace) through real gRPC channels: an in-place session's
// root stays at the origin facing its facing axis, and its root motion, integrated as an engine
// does in the header's axes and unit, retraces the world session of the same seed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "client/bvh_text.h"
#include "model/data/bvh.h"
#include "model/data/kinematics.h"
#include "tests/run_tool.h"
#include "tests/server/test_server.h"
#include "tests/temp_path.h"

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

// An engine's space: its axes as vectors and unit, and the request that asks for it.
struct EngineSpace {
  const char* name;
  v1::Axis up_axis, facing_axis;
  v1::LengthUnit unit;
  Vec3 up, facing;      // in the output's coordinates
  double unit_metres;
};

// Unreal's axes (z up, facing +x) in metres, and y up facing -x in centimetres: neither is the
// model's own space.
const EngineSpace kSpaces[] = {
    {"z up, facing +x, m", v1::AXIS_POSITIVE_Z, v1::AXIS_POSITIVE_X, v1::LENGTH_UNIT_METRES,
     {0, 0, 1}, {1, 0, 0}, 1.0},
    {"y up, facing -x, cm", v1::AXIS_POSITIVE_Y, v1::AXIS_NEGATIVE_X, v1::LENGTH_UNIT_CENTIMETRES,
     {0, 1, 0}, {-1, 0, 0}, 0.01},
};

v1::OpenSession in_place_open(int frames, const EngineSpace& e) {
  v1::OpenSession open = world_open(frames);
  auto* o = open.mutable_output();
  o->set_root_motion(v1::ROOT_MOTION_MODE_IN_PLACE);
  o->set_up_axis(e.up_axis);
  o->set_facing_axis(e.facing_axis);
  o->set_unit(e.unit);
  return open;
}

Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 times(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }

// A point of the model's space (y up, facing +z, right-handed; metres) in the engine's
// coordinates and unit: the model's x, y, z go to up x facing, up and facing.
Vec3 to_engine(const EngineSpace& e, const Vec3& p) {
  const Vec3 x = cross(e.up, e.facing);
  return times(add(add(times(x, p[0]), times(e.up, p[1])), times(e.facing, p[2])), 1 / e.unit_metres);
}
// v turned by h about the engine's up axis (right-handed): Rodrigues' formula.
Vec3 about_up(const EngineSpace& e, double h, const Vec3& v) {
  return add(add(times(v, std::cos(h)), times(cross(e.up, v), std::sin(h))),
             times(e.up, dot(e.up, v) * (1 - std::cos(h))));
}
Vec3 ground(const EngineSpace& e, const Vec3& v) { return add(v, times(e.up, -dot(e.up, v))); }

double wrapped_degrees(double radians) { return std::remainder(radians, 2 * kPi) * kDeg; }

class RootMotionIn : public ::testing::TestWithParam<EngineSpace> {};

TEST_P(RootMotionIn, InPlaceRootMotionIntegratedRetracesTheWorldSessionOverSixtySeconds) {
  const EngineSpace& e = GetParam();
  TestServer t;
  // One after the other, each alone in its batch: the same arithmetic, the same poses.
  const StreamResult world = run_stream(t.channel(), world_open(kFrames));
  const StreamResult local = run_stream(t.channel(), in_place_open(kFrames, e));
  ASSERT_TRUE(world.status.ok()) << world.status.error_message();
  ASSERT_TRUE(local.status.ok()) << local.status.error_message();
  ASSERT_EQ(world.frames.size(), static_cast<size_t>(kFrames));
  ASSERT_EQ(local.frames.size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(local.header.output().up_axis(), e.up_axis);
  EXPECT_EQ(local.header.output().facing_axis(), e.facing_axis);
  EXPECT_EQ(local.header.output().unit(), e.unit);
  EXPECT_EQ(local.header.skeleton().unit_metres(), e.unit_metres);
  EXPECT_FALSE(world.frames[5].has_root_motion());

  const Motion w = as_motion(world), l = as_motion(local);
  const double wu = w.skeleton.unit_metres, cm = 0.01 / e.unit_metres;  // 1 cm in engine units
  std::vector<Mat3> wr, lr;
  std::vector<Vec3> wp, lp;
  // The engine's character: placed where the world session starts, then moved by root motion.
  forward_kinematics(w.skeleton, w.frame(0), wr, wp);
  Vec3 position = ground(e, to_engine(e, times(wp[0], wu)));
  double heading = root_heading(wr[0]);
  double worst_path = 0, worst_heading = 0, worst_joint = 0, worst_origin = 0, worst_facing = 0;
  double distance = 0;
  for (int k = 0; k < kFrames; ++k) {
    const v1::RootMotion& m = local.frames[k].root_motion();
    ASSERT_EQ(m.dt() == 0, k == 0) << "frame " << k;
    const Vec3 velocity{m.velocity_x(), m.velocity_y(), m.velocity_z()};
    EXPECT_NEAR(dot(velocity, e.up), 0, 1e-9) << "ground velocity has no up component";
    const Vec3 step = about_up(e, heading, times(velocity, m.dt()));
    position = add(position, step);
    distance += std::sqrt(dot(step, step)) * e.unit_metres;
    heading += m.turn_rate() * m.dt();

    forward_kinematics(w.skeleton, w.frame(k), wr, wp);
    forward_kinematics(l.skeleton, l.frame(k), lr, lp);
    const Vec3 root = ground(e, to_engine(e, times(wp[0], wu)));
    const Vec3 off = add(position, times(root, -1));
    worst_path = std::max(worst_path, std::sqrt(dot(off, off)) / cm);
    worst_heading = std::max(worst_heading, std::abs(wrapped_degrees(heading - root_heading(wr[0]))));
    // The in-place root: above the origin, its forward (the model's local z) along the facing axis.
    const Vec3 root_ground = ground(e, lp[0]);
    worst_origin = std::max(worst_origin, std::sqrt(dot(root_ground, root_ground)) / cm);
    const Vec3 forward = ground(e, motion::apply(lr[0], e.facing));
    const double side = dot(cross(e.facing, forward), e.up);
    worst_facing = std::max(worst_facing, std::abs(std::atan2(side, dot(forward, e.facing)) * kDeg));
    // The whole pose, placed by the integrated root, is the world pose.
    for (size_t j = 0; j < wp.size(); ++j) {
      const Vec3 d = add(add(about_up(e, heading, lp[j]), position), times(to_engine(e, times(wp[j], wu)), -1));
      worst_joint = std::max(worst_joint, std::sqrt(dot(d, d)) / cm);
    }
  }
  std::printf("%s, over %.1f m: path %.2g cm, heading %.2g deg, joints %.2g cm, root off origin "
              "%.2g cm, off facing %.2g deg\n", e.name, distance, worst_path, worst_heading,
              worst_joint, worst_origin, worst_facing);
  EXPECT_GT(distance, 20.0) << "the character should travel over 60 s";
  EXPECT_LT(worst_path, 1.0) << "centimetres";
  EXPECT_LT(worst_heading, 1.0) << "degrees";
  EXPECT_LT(worst_origin, 0.01) << "centimetres";
  EXPECT_LT(worst_facing, 0.01) << "degrees";
  EXPECT_LT(worst_joint, 1.0) << "centimetres";
}

INSTANTIATE_TEST_SUITE_P(EngineSpaces, RootMotionIn, ::testing::ValuesIn(kSpaces),
                         [](const ::testing::TestParamInfo<EngineSpace>& info) {
                           return info.index == 0 ? std::string("ZUpFacingXMetres")
                                                  : std::string("YUpFacingMinusXCentimetres");
                         });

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

// motionctl's flags: an in-place BVH in z up and metres whose root stays at the origin, and the
// root motion beside it as CSV, one line per frame.
TEST(RootMotion, MotionctlWritesAnInPlaceBvhAndItsRootMotionCsv) {
  TestServer t;
  const auto bvh = temp_path("in-place.bvh"), csv = temp_path("in-place.csv");
  std::string out;
  ASSERT_EQ(run_tool(MOTION_BINARY_DIR "/client/motionctl --server " + t.address(),
                     "stream --frames 40 --rng-seed 4 --root-motion in_place --up z --unit m --out " +
                         bvh.string() + " --root-motion-out " + csv.string(), out), 0) << out;
  const Motion m = read_bvh(bvh.string(), 1.0);
  ASSERT_EQ(m.frames, 40);
  for (int f = 0; f < m.frames; ++f) {
    EXPECT_NEAR(m.frame(f)[0], 0, 1e-6) << "x";
    EXPECT_NEAR(m.frame(f)[1], 0, 1e-6) << "y";
    EXPECT_GT(m.frame(f)[2], 0.5) << "the hips' height above the ground, z up, metres";
  }
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "index,dt,velocity_x,velocity_y,velocity_z,turn_rate");
  int lines = 0;
  double forward = 0;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string cell[6];
    for (auto& c : cell) std::getline(row, c, ',');
    EXPECT_EQ(std::stoi(cell[0]), lines);
    forward += std::stod(cell[1]) * -std::stod(cell[3]);  // z up: the character faces -y
    ++lines;
  }
  EXPECT_EQ(lines, 40);
  EXPECT_GT(forward, 0.5) << "metres walked forward in 1.3 s";
  std::filesystem::remove(bvh);
  std::filesystem::remove(csv);
}

}  // namespace
}  // namespace motion::test
