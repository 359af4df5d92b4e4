// StreamGroup back-pressure end to end (docs/API.md, StreamGroup): many unpaced sessions whose
// client neither reads nor sends hold bounded memory, stop being stepped once the write in flight
// stalls, and are freed on cancel or at the idle timeout; a client that keeps sending commands
// that add events (opens, stops) but never reads has its call ended with RESOURCE_EXHAUSTED once
// 64 messages wait for it (server/transport/group_call.cpp).
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

// This process's resident set (the in-process server and its clients), in MB.
double rss_mb() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024;
  ADD_FAILURE() << "no VmRSS in /proc/self/status";
  return 0;
}

double metric(const TestServer& t, const std::string& series) {
  return sample(http_get(t.metrics_port(), "/metrics"), series);
}

// A StreamGroup call on a channel of its own that opens `sessions` unpaced sessions, then neither
// reads nor sends.
struct SilentGroup {
  SilentGroup(TestServer& t, int sessions) {
    grpc::ChannelArguments args;
    args.SetInt("test.unique", static_cast<int>(std::random_device{}() & 0x7fffffff));
    stub = v1::MotionSynthesis::NewStub(
        grpc::CreateCustomChannel(t.address(), grpc::InsecureChannelCredentials(), args));
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));  // hang guard
    stream = stub->StreamGroup(&ctx);
    v1::GroupRequest opens;
    for (int k = 0; k < sessions; ++k) {
      auto* c = opens.add_commands();
      c->set_key(static_cast<uint32_t>(k));
      c->mutable_command()->mutable_open()->set_rng_seed(static_cast<uint64_t>(k) + 1);
    }
    EXPECT_TRUE(stream->Write(opens));
  }
  grpc::ClientContext ctx;
  std::unique_ptr<v1::MotionSynthesis::Stub> stub;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GroupRequest, v1::GroupResponse>> stream;
};

// Frames the server made while a paced reading Stream (the clock) advanced `clock_frames`,
// less the clock's own.
double frames_over(TestServer& t, LiveStream& clock, int clock_frames) {
  const double before = metric(t, "motion_frames_generated_total");
  const size_t clock_before = clock.frames();
  EXPECT_TRUE(clock.wait_frames(clock_before + clock_frames));
  const double after = metric(t, "motion_frames_generated_total");
  return after - before - static_cast<double>(clock.frames() - clock_before);
}

// 1,000 unpaced sessions on a call that neither reads nor sends: once the write in flight stalls
// no session is due again (an unpaced one steps only after its frame is written), so frames stop
// being made while a paced Stream beside them (the clock) runs on, the process grows by a
// bounded amount and not further, and cancelling the call frees every session.
TEST(StreamGroupBackPressure, UnreadSessionsStopCostingHoldBoundedMemoryAndAreFreedOnCancel) {
  constexpr int kSessions = 1000;
  TestServer t([](server::ServerConfig& c) { c.max_sessions = kSessions + 1; });
  const double rss_before = rss_mb();
  SilentGroup group(t, kSessions);
  ASSERT_TRUE(eventually([&] { return metric(t, "motion_sessions_active") == kSessions; }));
  v1::OpenSession clock_open;
  clock_open.set_fps(120);
  LiveStream clock(t.channel(), clock_open);
  ASSERT_TRUE(clock.wait_frames(1));
  // Up to 2 of the clock's frames may be made but not yet received at either scrape.
  constexpr double kSlack = 2;
  for (int tries = 0; frames_over(t, clock, 30) > kSlack; ++tries)
    ASSERT_LT(tries, 100) << "frames were still being made after 100 clock intervals";
  const double rss_stalled = rss_mb();
  EXPECT_LE(frames_over(t, clock, 120), kSlack);  // a second of the clock: still none
  const double rss_later = rss_mb();
  RecordProperty("rss_mb", std::to_string(rss_before) + " " + std::to_string(rss_stalled) + " " +
                               std::to_string(rss_later));
  // Measured: +38-42 MB for 1,000 stalled sessions, +0.2 MB at most a second later.
  EXPECT_LT(rss_stalled - rss_before, 256) << "MB";
  EXPECT_LT(rss_later - rss_stalled, 16) << "MB";

  group.ctx.TryCancel();
  EXPECT_EQ(group.stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_TRUE(eventually([&] { return metric(t, "motion_sessions_active") == 1; }));  // the clock
  EXPECT_EQ(metric(t, "motion_sessions_ended_total{reason=\"cancelled\"}"), kSessions);
}

// The same stalled call with a short idle timeout: the server cancels it with all its sessions
// without the client doing anything; the client then reads what the transport held, and CANCELLED.
TEST(StreamGroupBackPressure, UnreadSessionsAreFreedAtTheIdleTimeout) {
  constexpr int kSessions = 200;
  TestServer t([](server::ServerConfig& c) {
    c.max_sessions = kSessions;
    c.idle_timeout_seconds = 1;
  });
  SilentGroup group(t, kSessions);
  ASSERT_TRUE(eventually([&] { return metric(t, "motion_sessions_active") == kSessions; }));
  ASSERT_TRUE(eventually([&] { return metric(t, "motion_sessions_active") == 0; }));
  EXPECT_EQ(metric(t, "motion_sessions_ended_total{reason=\"cancelled\"}"), kSessions);
  for (v1::GroupResponse msg; group.stream->Read(&msg);) {
  }
  EXPECT_EQ(group.stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
}

// A client that opens and stops sessions (a header with the skeleton, ~11 KB, and an end each,
// which newer frames do not replace) and never reads: once 64 messages of them wait, its next
// message ends the call with RESOURCE_EXHAUSTED and its running sessions with it. The client
// writes a round only once the server has read the last (it would otherwise run ahead into the
// transport's buffers), and reads only after the cut-off.
TEST(StreamGroupBackPressure, AClientThatSendsButNeverReadsIsEndedAtTheCutOff) {
  constexpr int kRunning = 10, kChurn = 50;
  TestServer t([](server::ServerConfig& c) { c.max_sessions = kRunning + kChurn; });
  // A small receive window, so that what the client reads after the cut-off is what the server
  // still held.
  auto stub = v1::MotionSynthesis::NewStub(small_window_channel(t));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));  // hang guard
  auto stream = stub->StreamGroup(&ctx);
  v1::GroupRequest running;
  for (uint32_t k = 0; k < kRunning; ++k) running.add_commands()->set_key(1000 + k);
  for (auto& c : *running.mutable_commands()) c.mutable_command()->mutable_open()->set_fps(30);
  ASSERT_TRUE(stream->Write(running));
  ASSERT_TRUE(eventually([&] { return metric(t, "motion_sessions_active") == kRunning; }));
  v1::GroupRequest churn;
  for (uint32_t k = 0; k < kChurn; ++k) churn.add_commands()->set_key(k);
  for (auto& c : *churn.mutable_commands()) c.mutable_command()->mutable_open()->set_max_frames(1000);
  for (uint32_t k = 0; k < kChurn; ++k) {
    auto* c = churn.add_commands();
    c->set_key(k);
    c->mutable_command()->mutable_stop();
  }
  int rounds = 0;
  for (bool cut = false; !cut; ++rounds) {
    ASSERT_LT(rounds, 1000) << "never cut off";  // 64 MB of headers take ~120 rounds
    ASSERT_TRUE(stream->Write(churn));
    const double started = kRunning + kChurn * (rounds + 1.0);
    ASSERT_TRUE(eventually([&] {
      const std::string text = http_get(t.metrics_port(), "/metrics");
      cut = sample(text, "motion_sessions_active") == 0;
      return cut || (sample(text, "motion_sessions_started_total") == started &&
                     sample(text, "motion_sessions_active") == kRunning);
    }));
  }
  // The 64 waiting messages were dropped at the cut-off: the client reads the one in flight at
  // most (65 when they were kept), then the status.
  int messages = 0;
  for (v1::GroupResponse msg; stream->Read(&msg);) ++messages;
  EXPECT_LE(messages, 2);
  const grpc::Status status = stream->Finish();
  RecordProperty("rounds", rounds);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << status.error_message();
  EXPECT_NE(status.error_message().find("64 messages"), std::string::npos) << status.error_message();
  EXPECT_EQ(metric(t, "motion_sessions_ended_total{reason=\"slow_reader\"}"), kRunning);
  EXPECT_EQ(metric(t, "motion_sessions_active"), 0);
}

}  // namespace
}  // namespace motion::test
