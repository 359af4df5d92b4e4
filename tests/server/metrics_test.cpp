// /metrics over real HTTP after streaming: the series exist and their values add up.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <regex>
#include <string>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

TEST(Metrics, SeriesAreSaneAfterStreaming) {
  TestServer t;
  const auto start = std::chrono::steady_clock::now();
  constexpr int kSessions = 4, kFrames = 25;
  int64_t paced_dropped = 0;
  for (int i = 0; i < kSessions; ++i) {
    v1::OpenSession open;
    open.set_max_frames(kFrames);
    if (i == 0) open.set_fps(60);
    const StreamResult r = run_stream(t.channel(), open);
    ASSERT_TRUE(r.status.ok());
    paced_dropped += r.end.dropped_frames();
  }
  v1::OpenSession bad;
  bad.set_fps(-1);
  EXPECT_FALSE(run_stream(t.channel(), bad).status.ok());
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));

  // The last step's frames are counted just after they are handed to the sessions.
  std::string response;
  EXPECT_TRUE(eventually([&] {
    response = http_get(t.metrics_port(), "/metrics");
    return response.find("\nmotion_frames_generated_total " + std::to_string(kSessions * kFrames) + "\n") !=
           std::string::npos;
  }));
  ASSERT_NE(response.find("200 OK"), std::string::npos) << response.substr(0, 200);
  EXPECT_EQ(sample(response, "motion_sessions_active"), 0);
  EXPECT_EQ(sample(response, "motion_sessions_started_total"), kSessions);
  EXPECT_EQ(sample(response, "motion_sessions_ended_total{reason=\"max_frames\"}"), kSessions);
  // Warm-up steps are not frames; every streamed frame is.
  EXPECT_EQ(sample(response, "motion_frames_generated_total"), kSessions * kFrames);
  // A paced frame is dropped only if its reader fell behind (possible on a loaded machine): the
  // counter is what the sessions reported.
  const double dropped = sample(response, "motion_frames_dropped_total");
  EXPECT_EQ(dropped, paced_dropped);
  EXPECT_LT(dropped, kFrames);
  const double steps = sample(response, "motion_step_duration_seconds_count");
  EXPECT_GE(steps, kFrames - 1);  // frame 0 of each session is the seed pose, not a step
  EXPECT_LE(steps, kSessions * (kFrames - 1));
  EXPECT_EQ(sample(response, "motion_batch_size_sum"), kSessions * (kFrames - 1));
  EXPECT_GT(sample(response, "motion_step_duration_seconds_sum"), 0);
  EXPECT_EQ(sample(response, "motion_queue_delay_seconds_count"), kSessions * kFrames);
  EXPECT_EQ(sample(response, "motion_frame_lateness_seconds_count") + dropped, kFrames);
  EXPECT_GE(sample(response, "motion_step_duration_seconds_bucket{le=\"+Inf\"}"), steps);
  EXPECT_NE(response.find("le=\"0.008333"), std::string::npos);  // buckets around 1/120 s
  // The durations are seconds inside the streaming's wall time: the steps ran one at a time (one
  // inference thread), and each queue delay or lateness is a span within it (a sum observed in
  // milliseconds fails).
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LE(sample(response, "motion_step_duration_seconds_sum"), elapsed);
  for (const std::string h : {"motion_queue_delay_seconds", "motion_frame_lateness_seconds"})
    EXPECT_LE(sample(response, h + "_sum"), sample(response, h + "_count") * elapsed) << h;
  EXPECT_EQ(sample(response,
                   "motion_rpcs_total{code=\"OK\",method=\"motion.v1.MotionSynthesis/Stream\"}"),
            kSessions);
  EXPECT_EQ(sample(response,
                   "motion_rpcs_total{code=\"INVALID_ARGUMENT\",method=\"motion.v1.MotionSynthesis/Stream\"}"),
            1);
  EXPECT_TRUE(std::regex_search(response, std::regex("motion_model_info\\{[^}]*active=\"true\"[^}]*version=\"v1\"[^}]*\\} 1")))
      << response;
  EXPECT_NE(response.find("motion_generate_sequences_total 0"), std::string::npos);
}

// While sessions run, motion_sessions_active is how many: three, two once one has ended, none
// once all have.
TEST(Metrics, SessionsActiveCountsTheRunningSessions) {
  TestServer t;
  const auto active = [&] { return sample(http_get(t.metrics_port(), "/metrics"), "motion_sessions_active"); };
  v1::OpenSession paced;
  paced.set_fps(30);
  {
    LiveStream a(t.channel(), paced), b(t.channel(), paced);
    auto c = std::make_unique<LiveStream>(t.channel(), paced);
    for (LiveStream* s : {&a, &b, c.get()}) ASSERT_TRUE(s->wait_frames(1));
    EXPECT_EQ(active(), 3);
    EXPECT_TRUE(c->finish(nullptr).ok());
    c.reset();
    EXPECT_TRUE(eventually([&] { return active() == 2; })) << active();
  }  // a and b are cancelled
  EXPECT_TRUE(eventually([&] { return active() == 0; })) << active();
  EXPECT_EQ(sample(http_get(t.metrics_port(), "/metrics"), "motion_sessions_started_total"), 3);
}

// A paced session whose client stops reading: the frames the server drops are counted while
// the session runs, and the counter ends at what the session's end reports.
TEST(Metrics, FramesDroppedRiseWhileAClientDoesNotRead) {
  TestServer t;
  const auto channel = small_window_channel(t);
  const auto dropped = [&] { return sample(http_get(t.metrics_port(), "/metrics"), "motion_frames_dropped_total"); };
  EXPECT_EQ(dropped(), 0);
  v1::OpenSession open;
  open.set_fps(240);
  LiveStream slow(channel, open, /*read=*/false);
  ASSERT_TRUE(eventually([&] { return dropped() > 0; }));
  slow.start_reading();
  v1::StreamRequest stop;
  stop.mutable_stop();
  slow.send(stop);
  v1::SessionEnd end;
  ASSERT_TRUE(slow.finish(&end).ok());
  EXPECT_GT(end.dropped_frames(), 0);
  EXPECT_EQ(dropped(), end.dropped_frames());
}

// Each way a session ends is counted under its reason. (shutdown: the exposer stops with the
// server, so the e2e SIGTERM test reads it from the log; error needs a failing generator.)
TEST(Metrics, EndedTotalCountsEveryReason) {
  TestServer t([](server::ServerConfig& c) { c.idle_timeout_seconds = 0.5; });
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  v1::OpenSession open;
  open.set_max_frames(2);
  ASSERT_TRUE(run_stream(t.channel(), open).status.ok());  // max_frames
  {  // bad_request: a bad command to a running session (a bad open is no session)
    LiveStream s(t.channel(), v1::OpenSession());
    ASSERT_TRUE(s.wait_frames(1));
    v1::StreamRequest noise;
    noise.mutable_set_noise_scale()->set_noise_scale(-1);
    s.send(noise);
    EXPECT_EQ(s.finish(nullptr).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {  // stopped
    LiveStream s(t.channel(), v1::OpenSession());
    ASSERT_TRUE(s.wait_frames(1));
    v1::StreamRequest stop;
    stop.mutable_stop();
    s.send(stop);
    EXPECT_TRUE(s.finish(nullptr).ok());
  }
  {  // client_closed: the client half-closes a running session
    LiveStream s(t.channel(), v1::OpenSession());
    ASSERT_TRUE(s.wait_frames(1));
    EXPECT_TRUE(s.finish(nullptr).ok());
  }
  {  // cancelled: the client goes away
    LiveStream s(t.channel(), v1::OpenSession());
    ASSERT_TRUE(s.wait_frames(1));
  }
  {  // idle: paced and paused, nothing moves
    v1::OpenSession paced;
    paced.set_fps(30);
    LiveStream s(t.channel(), paced);
    ASSERT_TRUE(s.wait_frames(1));
    v1::StreamRequest pause;
    pause.mutable_pause();
    s.send(pause);
    ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  }
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  const std::string m = http_get(t.metrics_port(), "/metrics");
  for (const char* reason : {"max_frames", "bad_request", "stopped", "client_closed", "cancelled", "idle"})
    EXPECT_EQ(sample(m, std::string("motion_sessions_ended_total{reason=\"") + reason + "\"}"), 1) << reason;
  EXPECT_EQ(sample(m, "motion_sessions_started_total"), 6);
}

TEST(Metrics, GenerateCallsAreCounted) {
  TestServer t;
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  for (int count : {2, 0}) {  // one that runs, one INVALID_ARGUMENT
    grpc::ClientContext ctx;
    v1::GenerateRequest req;
    req.set_count(count);
    req.set_frames(3);
    auto reader = stub->Generate(&ctx, req);
    v1::GenerateResponse msg;
    while (reader->Read(&msg)) {
    }
    EXPECT_EQ(reader->Finish().ok(), count > 0);
  }
  // The last step's frames are counted just after they are handed to the call.
  std::string m;
  EXPECT_TRUE(eventually([&] {
    m = http_get(t.metrics_port(), "/metrics");
    return sample(m, "motion_frames_generated_total") == 6;
  }));
  EXPECT_EQ(sample(m, "motion_rpcs_total{code=\"OK\",method=\"motion.v1.MotionSynthesis/Generate\"}"), 1);
  EXPECT_EQ(sample(m, "motion_rpcs_total{code=\"INVALID_ARGUMENT\",method=\"motion.v1.MotionSynthesis/Generate\"}"), 1);
  EXPECT_EQ(sample(m, "motion_generate_sequences_total"), 2);
}

// The standard process metrics, of this test process (the server runs in it): plausible values,
// and CPU time that grows while the server generates 5,000 frames.
TEST(Metrics, ProcessMetricsArePlausibleAndCpuGrowsWithWork) {
  TestServer t;
  const std::string before = http_get(t.metrics_port(), "/metrics");
  const double cpu_before = sample(before, "process_cpu_seconds_total");
  EXPECT_GE(cpu_before, 0);
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  v1::GenerateRequest req;
  req.set_count(1);
  req.set_frames(5000);
  auto reader = stub->Generate(&ctx, req);
  for (v1::GenerateResponse msg; reader->Read(&msg);) {
  }
  ASSERT_TRUE(reader->Finish().ok());

  const std::string after = http_get(t.metrics_port(), "/metrics");
  EXPECT_NE(after.find("# TYPE process_cpu_seconds_total counter"), std::string::npos);
  EXPECT_GT(sample(after, "process_cpu_seconds_total"), cpu_before);
  // At least the loaded model's weights are resident.
  EXPECT_GT(sample(after, "process_resident_memory_bytes"),
            static_cast<double>(std::filesystem::file_size(default_model_dir() + "/weights.native")));
  EXPECT_GE(sample(after, "process_virtual_memory_bytes"), sample(after, "process_resident_memory_bytes"));
  const double fds = sample(after, "process_open_fds");
  EXPECT_GE(fds, 2);  // the gRPC and the metrics listeners at least
  EXPECT_LE(fds, sample(after, "process_max_fds"));
  const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const double started = sample(after, "process_start_time_seconds");
  EXPECT_LE(started, now);
  EXPECT_GT(started, now - 24 * 3600);  // this test process started today
}

TEST(Metrics, EmptyAddressTurnsTheExposerOff) {
  TestServer t([](server::ServerConfig& c) { c.metrics = ""; });
  EXPECT_EQ(t.metrics_port(), 0);
  v1::OpenSession open;
  open.set_max_frames(2);
  EXPECT_TRUE(run_stream(t.channel(), open).status.ok());  // serving without it
}

}  // namespace
}  // namespace motion::test
