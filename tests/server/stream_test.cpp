// Stream: the success path, 50 concurrent sessions against a direct generator run, pacing,
// back-pressure from a client that never reads, and disconnects.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <thread>

#include "server/stream_call.h"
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
  EXPECT_NE(r.header.style(), v1::STYLE_MODE_UNSPECIFIED);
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

TEST(Stream, PositionsAndFeaturesFormats) {
  TestServer t;
  const auto& info = t.server().registry().get("v1")->info();
  v1::OpenSession open;
  open.set_max_frames(3);
  open.set_format(v1::OUTPUT_FORMAT_POSITIONS);
  StreamResult r = run_stream(t.channel(), open);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(static_cast<size_t>(r.frames[0].values_size()), 3 * info.joint_names.size());
  EXPECT_EQ(r.header.value_names(0), info.joint_names[0] + ".x");
  open.set_format(v1::OUTPUT_FORMAT_FEATURES);
  r = run_stream(t.channel(), open);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(static_cast<size_t>(r.frames[0].values_size()), info.feature_names.size());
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
      results[i] = run_stream(t.channel(), open);
    });
  for (auto& th : threads) th.join();

  auto direct = load_generator(default_model_dir(), 1);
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
grpc::ChannelArguments small_window() {
  grpc::ChannelArguments args;
  args.SetInt("grpc.http2.bdp_probe", 0);
  args.SetInt("grpc.http2.lookahead_bytes", 16384);
  args.SetInt("test.unique", static_cast<int>(std::random_device{}() & 0x7fffffff));
  return args;
}

void never_read(TestServer& t, double fps) {
  auto channel = grpc::CreateCustomChannel(t.address(), grpc::InsecureChannelCredentials(), small_window());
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
