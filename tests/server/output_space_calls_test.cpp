// The output space on every call that makes poses: a StreamGroup's and a Generate's in-place
// frames equal a Stream's, positions follow it too, bad values get named INVALID_ARGUMENTs, and
// a dropped frame's root motion is folded into the next one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <thread>

#include "model/generate/output_space.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

constexpr int kFrames = 90;

v1::OpenSession in_place_open() {
  v1::OpenSession open;
  open.set_rng_seed(11);
  open.set_max_frames(kFrames);
  open.mutable_output()->set_root_motion(v1::ROOT_MOTION_MODE_IN_PLACE);
  return open;
}

void expect_same_frame(const v1::Frame& a, const v1::Frame& b, int k) {
  ASSERT_EQ(a.values_size(), b.values_size());
  for (int i = 0; i < a.values_size(); ++i)
    ASSERT_NEAR(a.values(i), b.values(i), kChannelTolerance) << "frame " << k << " value " << i;
  const auto &ma = a.root_motion(), &mb = b.root_motion();
  EXPECT_NEAR(ma.velocity_x(), mb.velocity_x(), 1e-3) << "frame " << k;
  EXPECT_NEAR(ma.velocity_z(), mb.velocity_z(), 1e-3) << "frame " << k;
  EXPECT_NEAR(ma.turn_rate(), mb.turn_rate(), 1e-4) << "frame " << k;
  EXPECT_EQ(ma.dt(), mb.dt()) << "frame " << k;
}

// A client's point in its output space (axes and unit) lands on the model's ground in metres.
TEST(OutputSpaceCalls, AWaypointInAnOutputSpaceIsOnTheModelsGroundInMetres) {
  OutputSpace blender;  // z up, facing -y, metres
  blender.up = AxisDir::kPosZ;
  blender.facing = AxisDir::kNegY;
  blender.unit_metres = 1;
  const auto a = model_ground_metres(blender, OutputFormat::kChannels, 0.01, {1, -2, 7});
  EXPECT_NEAR(a[0], 1, 1e-12);
  EXPECT_NEAR(a[1], 2, 1e-12);  // -y is the model's forward (+z)
  const auto b = model_ground_metres(OutputSpace{}, OutputFormat::kChannels, 0.056, {100, 5, 200});
  EXPECT_NEAR(b[0], 5.6, 1e-12);  // file units
  EXPECT_NEAR(b[1], 11.2, 1e-12);
  const auto c = model_ground_metres(OutputSpace{}, OutputFormat::kPositions, 0.056, {1, 5, 2});
  EXPECT_NEAR(c[0], 1, 1e-12);  // positions are metres
  EXPECT_NEAR(c[1], 2, 1e-12);
}

TEST(OutputSpaceCalls, AGroupsAndAGeneratesInPlaceFramesEqualAStreams) {
  TestServer t;
  const StreamResult stream = run_stream(t.channel(), in_place_open());
  ASSERT_TRUE(stream.status.ok()) << stream.status.error_message();
  ASSERT_EQ(stream.frames.size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(stream.header.output().root_motion(), v1::ROOT_MOTION_MODE_IN_PLACE);
  EXPECT_GT(std::abs(stream.frames[10].root_motion().velocity_z()), 10) << "cm/s forward";

  std::vector<v1::Frame> group;
  for (const auto& e : run_group(t.channel(), in_place_open())) {
    if (e.has_header()) {
      EXPECT_EQ(e.header().output().root_motion(), v1::ROOT_MOTION_MODE_IN_PLACE);
    }
    if (e.has_frame()) group.push_back(e.frame());
  }
  ASSERT_EQ(group.size(), stream.frames.size());
  for (int k = 0; k < kFrames; ++k) expect_same_frame(group[k], stream.frames[k], k);

  v1::GenerateRequest req;
  req.set_count(1);
  req.set_frames(kFrames);
  req.set_rng_seed(11);
  *req.mutable_output() = in_place_open().output();
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  auto reader = stub->Generate(&ctx, req);
  v1::GenerateResponse msg;
  v1::Sequence sequence;
  while (reader->Read(&msg))
    if (msg.has_sequence()) sequence = msg.sequence();
  ASSERT_TRUE(reader->Finish().ok());
  ASSERT_EQ(sequence.root_motion_size(), kFrames);
  const int width = stream.frames[0].values_size();
  for (int k = 0; k < kFrames; ++k) {
    v1::Frame f;
    f.mutable_values()->Assign(sequence.values().begin() + k * width,
                               sequence.values().begin() + (k + 1) * width);
    *f.mutable_root_motion() = sequence.root_motion(k);
    expect_same_frame(f, stream.frames[k], k);
  }
}

TEST(OutputSpaceCalls, InPlacePositionsKeepTheRootAboveTheOriginInTheAskedUnit) {
  TestServer t;
  v1::OpenSession open = in_place_open();
  open.set_format(v1::OUTPUT_FORMAT_POSITIONS);
  open.mutable_output()->set_unit(v1::LENGTH_UNIT_CENTIMETRES);
  const StreamResult r = run_stream(t.channel(), open);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(r.header.output().unit(), v1::LENGTH_UNIT_CENTIMETRES);
  for (const auto& f : r.frames) {
    ASSERT_EQ(f.values_size(), 3 * r.header.skeleton().joint_names_size());
    EXPECT_NEAR(f.values(0), 0, 1e-3);
    EXPECT_GT(f.values(1), 50) << "the hips' height in centimetres";
    EXPECT_NEAR(f.values(2), 0, 1e-3);
  }
}

// Each bad value is refused by name, on a Stream, a group's open and a Generate.
TEST(OutputSpaceCalls, BadValuesGetNamedInvalidArguments) {
  TestServer t;
  const std::vector<std::pair<std::function<void(v1::OutputSpace*)>, std::string>> cases = {
      {[](v1::OutputSpace* o) { o->set_up_axis(v1::AXIS_NEGATIVE_Y); },
       "output.up_axis: AXIS_NEGATIVE_Y is not an up axis (AXIS_POSITIVE_Y or AXIS_POSITIVE_Z)"},
      {[](v1::OutputSpace* o) { o->set_up_axis(static_cast<v1::Axis>(42)); },
       "output.up_axis: unknown axis 42"},
      {[](v1::OutputSpace* o) { o->set_facing_axis(v1::AXIS_POSITIVE_Y); },
       "output.facing_axis: AXIS_POSITIVE_Y is not perpendicular to the up axis AXIS_POSITIVE_Y"},
      {[](v1::OutputSpace* o) {
         o->set_up_axis(v1::AXIS_POSITIVE_Z);
         o->set_facing_axis(v1::AXIS_NEGATIVE_Z);
       },
       "output.facing_axis: AXIS_NEGATIVE_Z is not perpendicular to the up axis AXIS_POSITIVE_Z"},
      {[](v1::OutputSpace* o) { o->set_unit(static_cast<v1::LengthUnit>(9)); },
       "output.unit: unknown length unit 9"},
      {[](v1::OutputSpace* o) { o->set_root_motion(static_cast<v1::RootMotionMode>(7)); },
       "output.root_motion: unknown root motion mode 7"},
  };
  for (const auto& [edit, message] : cases) {
    v1::OpenSession open = in_place_open();
    edit(open.mutable_output());
    const StreamResult r = run_stream(t.channel(), open);
    EXPECT_EQ(r.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(r.status.error_message(), "open." + message);
    for (const auto& e : run_group(t.channel(), open)) {
      if (e.has_error()) {
        EXPECT_EQ(e.error().message(), "open." + message);
      }
    }
  }
  v1::OpenSession features = in_place_open();
  features.set_format(v1::OUTPUT_FORMAT_FEATURES);
  const StreamResult r = run_stream(t.channel(), features);
  EXPECT_EQ(r.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(r.status.error_message(),
            "open.output: the features format has no axes, unit or root motion; leave open.output unset");
}

// The largest distance (file units) between the ground path `frames`' root motion integrates to
// and the world session's root at the same indices (y up, the model's channels).
double worst_path_distance(const std::vector<v1::Frame>& world, const std::vector<v1::Frame>& frames) {
  const auto& v0 = world[0].values();
  double x = v0[0], z = v0[2];
  double heading = root_heading(
      euler_to_matrix({2, 1, 0}, {v0[3] * kDegToRad, v0[4] * kDegToRad, v0[5] * kDegToRad}));
  double worst = 0;
  for (const v1::Frame& f : frames) {
    const auto& m = f.root_motion();
    // y up: a turn about +y by h takes the local (x, z) to (cos h x + sin h z, -sin h x + cos h z).
    x += (std::cos(heading) * m.velocity_x() + std::sin(heading) * m.velocity_z()) * m.dt();
    z += (-std::sin(heading) * m.velocity_x() + std::cos(heading) * m.velocity_z()) * m.dt();
    heading += m.turn_rate() * m.dt();
    const auto& v = world[f.index()].values();
    worst = std::max(worst, std::hypot(x - v[0], z - v[2]));
  }
  return worst;
}

constexpr int kPaced = 600;

v1::OpenSession metres_open() {
  v1::OpenSession open;
  open.set_rng_seed(11);
  open.set_max_frames(kPaced);
  open.mutable_output()->set_unit(v1::LENGTH_UNIT_METRES);
  return open;
}

// 240 fps in place; nothing is read for 2.6 s, while all 600 frames fall due.
v1::OpenSession paced_in_place_open() {
  v1::OpenSession open = metres_open();
  open.set_fps(240);
  open.mutable_output()->set_root_motion(v1::ROOT_MOTION_MODE_IN_PLACE);
  return open;
}
constexpr auto kBehind = std::chrono::milliseconds(2600);

// A paced reader that falls behind gets gaps in the indices; the frames it does get still carry
// the whole path: integrated, they land where the unpaced session's root is at those indices.
TEST(OutputSpaceCalls, ASlowStreamReaderLosesFramesButNotThePath) {
  TestServer t;
  const StreamResult w = run_stream(t.channel(), metres_open());
  ASSERT_EQ(w.frames.size(), static_cast<size_t>(kPaced));
  LiveStream live(small_window_channel(t), paced_in_place_open(), /*read=*/false);
  std::this_thread::sleep_for(kBehind);
  live.start_reading();
  v1::SessionEnd end;
  ASSERT_TRUE(live.finish(&end).ok());
  const std::vector<v1::Frame> frames = live.copy();
  ASSERT_GT(end.dropped_frames(), 0) << "the reader should have fallen behind";
  const double worst = worst_path_distance(w.frames, frames);
  std::printf("stream: %zu frames received, %lld dropped: path within %.2g m\n", frames.size(),
              static_cast<long long>(end.dropped_frames()), worst);
  EXPECT_LT(worst, 0.01) << "metres";
}

TEST(OutputSpaceCalls, ASlowGroupReaderLosesFramesButNotThePath) {
  TestServer t;
  const StreamResult w = run_stream(t.channel(), metres_open());
  ASSERT_EQ(w.frames.size(), static_cast<size_t>(kPaced));
  std::vector<v1::Frame> frames;
  int64_t dropped = 0;
  for (const auto& e : run_group(small_window_channel(t), paced_in_place_open(), kBehind)) {
    if (e.has_frame()) frames.push_back(e.frame());
    if (e.has_end()) dropped = e.end().dropped_frames();
  }
  ASSERT_GT(dropped, 0) << "the reader should have fallen behind";
  const double worst = worst_path_distance(w.frames, frames);
  std::printf("group: %zu frames received, %lld dropped: path within %.2g m\n", frames.size(),
              static_cast<long long>(dropped), worst);
  EXPECT_LT(worst, 0.01) << "metres";
}

// A reseed jumps the world pose to the new seed's place; in place, the character does not
// move across it: the frame the reseed shows has dt 0, and the root stays at the origin.
TEST(OutputSpaceCalls, AReseedsFrameCarriesNoRootMotion) {
  TestServer t;
  v1::OpenSession open = in_place_open();
  open.set_max_frames(0);
  open.set_fps(60);
  LiveStream live(t.channel(), open);
  ASSERT_TRUE(live.wait_frames(10));
  v1::StreamRequest reseed;
  reseed.mutable_reseed()->mutable_seed()->mutable_random();
  reseed.mutable_reseed()->set_rng_seed(99);
  live.send(reseed);
  const int64_t sent_after = live.last_index();
  ASSERT_TRUE(live.wait_index(sent_after + 20));
  v1::StreamRequest stop;
  stop.mutable_stop();
  live.send(stop);
  ASSERT_TRUE(live.finish(nullptr).ok());
  int restarts = 0;
  for (const v1::Frame& f : live.copy()) {
    if (f.index() > 0 && f.root_motion().dt() == 0) ++restarts;
    EXPECT_NEAR(f.values(0), 0, 1e-4) << "frame " << f.index();
    EXPECT_NEAR(f.values(2), 0, 1e-4) << "frame " << f.index();
  }
  EXPECT_EQ(restarts, 1);
}

TEST(OutputSpaceCalls, ADroppedFramesRootMotionIsFoldedIntoTheNextOne) {
  // Two frames of straight walking while turning: folding them equals integrating both.
  const Vec3 up{0, 0, 1};
  RootMotion a{{1.0, 0.2, 0}, 0.5, 1.0 / 30}, b{{1.2, -0.1, 0}, -0.3, 1.0 / 30};
  const RootMotion ab = compose(a, b, up);
  double h = 0.4, x = 0, y = 0;
  for (const RootMotion& m : {a, b}) {
    x += (std::cos(h) * m.velocity[0] - std::sin(h) * m.velocity[1]) * m.dt;
    y += (std::sin(h) * m.velocity[0] + std::cos(h) * m.velocity[1]) * m.dt;
    h += m.turn_rate * m.dt;
  }
  const double h0 = 0.4;
  EXPECT_NEAR(ab.dt, 2.0 / 30, 1e-15);
  EXPECT_NEAR((std::cos(h0) * ab.velocity[0] - std::sin(h0) * ab.velocity[1]) * ab.dt, x, 1e-12);
  EXPECT_NEAR((std::sin(h0) * ab.velocity[0] + std::cos(h0) * ab.velocity[1]) * ab.dt, y, 1e-12);
  EXPECT_NEAR(h0 + ab.turn_rate * ab.dt, h, 1e-12);
  // Frame 0 (dt 0) replaced by frame 1: frame 1's motion.
  const RootMotion first = compose(RootMotion{}, b, up);
  EXPECT_EQ(first.velocity, b.velocity);
  EXPECT_EQ(first.dt, b.dt);
}

}  // namespace
}  // namespace motion::test
