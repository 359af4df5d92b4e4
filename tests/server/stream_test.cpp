// Stream: the success path, 50 concurrent sessions against a direct generator run, pacing,
// back-pressure from a client that never reads, and disconnects.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <thread>

#include "server/transport/stream_call.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

TEST(Stream, HeaderThenFramesInOrderThenEnd) {
  TestServer t;
  v1::OpenSession open;
  open.set_rng_seed(42);
  open.set_max_frames(30);
  const StreamResult r = run_stream(t.channel(), open);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  const auto& info = t.server().registry().get("v1")->info();
  EXPECT_FALSE(r.header.session_id().empty());
  EXPECT_EQ(r.header.model_version(), "v1");
  EXPECT_EQ(r.header.rng_seed(), 42u);
  EXPECT_EQ(r.header.max_frames(), 30);
  EXPECT_EQ(r.header.format(), v1::OUTPUT_FORMAT_CHANNELS);
  EXPECT_EQ(r.header.style(), info.default_style == StyleMode::kOnes ? v1::STYLE_MODE_ONES
                                                                     : v1::STYLE_MODE_CURRENT);
  EXPECT_EQ(r.header.model_fps(), info.fps);
  EXPECT_EQ(static_cast<size_t>(r.header.value_names_size()), info.channel_names.size());
  EXPECT_EQ(r.header.skeleton().joint_names_size(), r.header.skeleton().joint_parents_size());
  EXPECT_EQ(r.header.skeleton().joint_parents(0), -1);
  EXPECT_NE(r.header.skeleton().bvh_hierarchy().find("ROOT"), std::string::npos);
  ASSERT_EQ(r.frames.size(), 30u);
  for (size_t i = 0; i < r.frames.size(); ++i) {
    EXPECT_EQ(r.frames[i].index(), static_cast<int64_t>(i));
    EXPECT_DOUBLE_EQ(r.frames[i].time_seconds(), static_cast<double>(i) / info.fps);
    EXPECT_EQ(r.frames[i].values_size(), r.header.value_names_size());
    EXPECT_TRUE(r.frames[i].has_sent_time());
    EXPECT_FALSE(r.frames[i].has_due_time());  // unpaced
  }
  EXPECT_EQ(r.end.reason(), v1::END_REASON_MAX_FRAMES);
  EXPECT_EQ(r.end.frames(), 30);
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
}

// Positions (metres) and features against a direct run in the same format. Positions: 1e-5 m
// (float rounding of a batch against a batch of one is ~1e-6 m); features are normalised.
TEST(Stream, PositionsAndFeaturesFormats) {
  TestServer t;
  const auto& info = t.server().registry().get("v1")->info();
  auto direct = load_native_generator(default_model_dir());
  struct Case {
    v1::OutputFormat proto;
    OutputFormat format;
    size_t width;
    std::string first_name;
    double tolerance;
  };
  const std::vector<Case> cases = {
      {v1::OUTPUT_FORMAT_POSITIONS, OutputFormat::kPositions, 3 * info.joint_names.size(),
       info.joint_names[0] + ".x", 1e-5},
      {v1::OUTPUT_FORMAT_FEATURES, OutputFormat::kFeatures, info.feature_names.size(),
       info.feature_names[0], 1e-5},
  };
  for (const Case& c : cases) {
    v1::OpenSession open;
    open.set_max_frames(8);
    open.set_rng_seed(21);
    open.set_format(c.proto);
    const StreamResult r = run_stream(t.channel(), open);
    ASSERT_TRUE(r.status.ok()) << r.status.error_message();
    EXPECT_EQ(r.header.format(), c.proto);
    ASSERT_EQ(static_cast<size_t>(r.header.value_names_size()), c.width);
    EXPECT_EQ(r.header.value_names(0), c.first_name);
    ASSERT_EQ(r.frames.size(), 8u);
    const auto expected =
        direct_frames(*direct, Seed{}, 21, 1, from_proto(r.header.style()), c.format, 8);
    for (int f = 0; f < 8; ++f)
      EXPECT_LT(max_abs_diff(r.frames[f], expected[f]), c.tolerance) << c.first_name << " frame " << f;
  }
}

// rng_seed 0: the server picks a seed, reports it, and the frames are that seed's.
TEST(Stream, RngSeedZeroIsPickedAndReported) {
  TestServer t;
  v1::OpenSession open;
  open.set_max_frames(6);
  const StreamResult a = run_stream(t.channel(), open), b = run_stream(t.channel(), open);
  ASSERT_TRUE(a.status.ok() && b.status.ok());
  EXPECT_NE(a.header.rng_seed(), 0u);
  EXPECT_NE(a.header.rng_seed(), b.header.rng_seed());
  auto direct = load_native_generator(default_model_dir());
  const auto expected = direct_frames(*direct, Seed{}, a.header.rng_seed(), 1,
                                      from_proto(a.header.style()), OutputFormat::kChannels, 6);
  ASSERT_EQ(a.frames.size(), 6u);
  for (int f = 0; f < 6; ++f) EXPECT_LT(max_abs_diff(a.frames[f], expected[f]), kChannelTolerance);
}

// max_frames 0 falls back to the server's max_frames_per_session.
TEST(Stream, MaxFramesZeroFallsBackToTheServerCap) {
  TestServer t([](server::ServerConfig& c) { c.max_frames_per_session = 7; });
  const StreamResult r = run_stream(t.channel(), v1::OpenSession());
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(r.header.max_frames(), 7);
  EXPECT_EQ(r.frames.size(), 7u);
  EXPECT_EQ(r.end.reason(), v1::END_REASON_MAX_FRAMES);
}

// A pose seed (continuing from another replica's last two frames) through the server.
TEST(Stream, PoseSeedStartsFromThePose) {
  TestServer t;
  v1::OpenSession first;
  first.set_max_frames(5);
  first.set_rng_seed(3);
  const StreamResult a = run_stream(t.channel(), first);
  ASSERT_TRUE(a.status.ok());
  ASSERT_EQ(a.frames.size(), 5u);
  v1::OpenSession next;
  next.set_max_frames(6);
  next.set_rng_seed(4);
  auto* pose = next.mutable_seed()->mutable_pose();
  for (float v : a.frames[4].values()) pose->add_values(v);
  for (float v : a.frames[3].values()) pose->add_previous_values(v);
  const StreamResult r = run_stream(t.channel(), next);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  ASSERT_EQ(r.frames.size(), 6u);
  Seed seed;
  seed.kind = Seed::Kind::kPose;
  seed.pose.assign(a.frames[4].values().begin(), a.frames[4].values().end());
  seed.previous_pose.assign(a.frames[3].values().begin(), a.frames[3].values().end());
  auto direct = load_native_generator(default_model_dir());
  const auto expected =
      direct_frames(*direct, seed, 4, 1, from_proto(r.header.style()), OutputFormat::kChannels, 6);
  for (int f = 0; f < 6; ++f)
    EXPECT_LT(max_abs_diff(r.frames[f], expected[f]), kChannelTolerance) << "frame " << f;
}

// 50 sessions at once: each gets its own frames, in order, with no gaps, equal to what the
// generator gives for its seed and noise when run alone (so batching mixes nothing up).
TEST(Stream, FiftyConcurrentStreamsMatchDirectGenerator) {
  TestServer t;
  constexpr int kSessions = 50, kFrames = 20;
  std::vector<StreamResult> results(kSessions);
  std::vector<std::thread> threads;
  for (int i = 0; i < kSessions; ++i)
    threads.emplace_back([&, i] {
      v1::OpenSession open;
      open.set_rng_seed(1000 + i);
      open.set_noise_scale(0.5f + 0.25f * static_cast<float>(i % 3));
      open.set_max_frames(kFrames);
      // 50 new connections at once: one connect failed once in CI ("failed to connect to all
      // addresses"), before any server code ran; waiting for ready retries it.
      results[i] = run_stream(t.channel(), open, /*wait_for_ready=*/true);
    });
  for (auto& th : threads) th.join();

  auto direct = load_native_generator(default_model_dir());
  double worst = 0;
  std::set<std::string> ids;
  for (int i = 0; i < kSessions; ++i) {
    const StreamResult& r = results[i];
    ASSERT_TRUE(r.status.ok()) << "session " << i << ": " << r.status.error_message();
    ids.insert(r.header.session_id());
    ASSERT_EQ(r.frames.size(), static_cast<size_t>(kFrames)) << "session " << i;
    const auto expected =
        direct_frames(*direct, Seed{}, 1000 + i, 0.5f + 0.25f * static_cast<float>(i % 3),
                      from_proto(r.header.style()), OutputFormat::kChannels, kFrames);
    for (int f = 0; f < kFrames; ++f) {
      ASSERT_EQ(r.frames[f].index(), f) << "session " << i;
      const double d = max_abs_diff(r.frames[f], expected[f]);
      worst = std::max(worst, d);
      ASSERT_LT(d, kChannelTolerance) << "session " << i << " frame " << f;
    }
  }
  EXPECT_EQ(ids.size(), static_cast<size_t>(kSessions));
  std::cout << "largest difference from the direct run: " << worst << "\n";
}

TEST(Stream, PacedFramesAreDueAtTheirFps) {
  TestServer t;
  v1::OpenSession open;
  open.set_fps(60);
  open.set_max_frames(15);
  const auto t0 = std::chrono::steady_clock::now();
  const StreamResult r = run_stream(t.channel(), open);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  // A loaded machine may drop a frame that went stale behind the one in flight; it is counted.
  EXPECT_EQ(r.frames.size() + r.end.dropped_frames(), 15u);
  EXPECT_GE(elapsed, 14.0 / 60 - 0.005);
  auto seconds = [](const google::protobuf::Timestamp& ts) { return ts.seconds() + ts.nanos() * 1e-9; };
  for (size_t i = 0; i < r.frames.size(); ++i) {
    ASSERT_TRUE(r.frames[i].has_due_time());
    EXPECT_GE(seconds(r.frames[i].sent_time()), seconds(r.frames[i].due_time()) - 1e-4);
    if (i > 0) {
      const double steps = r.frames[i].index() - r.frames[i - 1].index();
      EXPECT_NEAR(seconds(r.frames[i].due_time()) - seconds(r.frames[i - 1].due_time()), steps / 60, 1e-3);
    }
  }
  EXPECT_EQ(r.header.fps(), 60);
}

// A client that opens a stream and never reads: flow control stalls the writes, and the
// session holds at most one frame (unpaced) or two (paced, with a drop counter) meanwhile.
void never_read(TestServer& t, double fps) {
  auto channel = small_window_channel(t);
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  auto stream = stub->Stream(&ctx);
  v1::OpenSession open;
  open.set_fps(fps);
  ASSERT_TRUE(stream->Write(open_request(open)));
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == 1; }));
  auto call = t.server().sessions().all().at(0);
  // A session that reads, at the same fps: its frame indices are the server's clock. The
  // transport has stalled once the silent session sent nothing while the clock ran 30 frames
  // (a session whose writes complete is stepped alongside it).
  LiveStream clock(t.channel(), open);
  ASSERT_TRUE(clock.wait_frames(1));
  for (int64_t sent = -1;;) {
    const int64_t now = call->stats().frames_sent;
    if (now == sent && now > 0) break;
    sent = now;
    ASSERT_TRUE(clock.wait_index(clock.last_index() + 30));
  }
  const auto a = call->stats();
  ASSERT_TRUE(clock.wait_index(clock.last_index() + 30));
  const auto b = call->stats();
  EXPECT_EQ(a.frames_sent, b.frames_sent);
  EXPECT_LE(b.buffered_frames, fps > 0 ? 2 : 1);
  if (fps > 0)
    EXPECT_GT(b.frames_dropped, a.frames_dropped);  // time goes on, frames are dropped
  else
    EXPECT_EQ(b.frames_dropped, 0);
  std::cout << "stalled after " << b.frames_sent << " frames, " << b.buffered_frames
            << " buffered, " << b.frames_dropped << " dropped\n";
  ctx.TryCancel();
  stream->Finish();
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 1; }));  // the clock's
}

TEST(Stream, UnpacedClientThatNeverReadsDoesNotGrowTheBuffer) {
  TestServer t;
  never_read(t, 0);
}

TEST(Stream, PacedClientThatNeverReadsDropsFramesInsteadOfBuffering) {
  TestServer t;
  never_read(t, 240);
}

TEST(Stream, DisconnectFreesTheSessionAtOnce) {
  TestServer t;
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  auto stream = stub->Stream(&ctx);
  ASSERT_TRUE(stream->Write(open_request(v1::OpenSession())));
  v1::StreamResponse msg;
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(stream->Read(&msg));
  EXPECT_EQ(t.server().sessions().size(), 1u);
  EXPECT_EQ(t.server().registry().get("v1")->sessions.load(), 1);
  ctx.TryCancel();
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  EXPECT_EQ(t.server().registry().get("v1")->sessions.load(), 0);
  EXPECT_TRUE(eventually([&] { return t.server().scheduler().size() == 0; }));
  stream->Finish();
}

}  // namespace
}  // namespace motion::test

namespace motion::test {
namespace {

TEST(Stream, IdleSessionIsEndedAfterTheTimeout) {
  TestServer t([](server::ServerConfig& c) { c.idle_timeout_seconds = 0.5; });
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  auto stream = stub->Stream(&ctx);
  v1::OpenSession open;
  open.set_fps(30);
  ASSERT_TRUE(stream->Write(open_request(open)));
  v1::StreamResponse msg;
  ASSERT_TRUE(stream->Read(&msg));
  v1::StreamRequest pause;
  pause.mutable_pause();
  ASSERT_TRUE(stream->Write(pause));  // nothing moves in either direction from now on
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  while (stream->Read(&msg)) {
  }
  EXPECT_FALSE(stream->Finish().ok());
}

}  // namespace
}  // namespace motion::test
