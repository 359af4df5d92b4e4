// /metrics over real HTTP after streaming: the series exist and their values add up.
#include <gtest/gtest.h>

#include <regex>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

TEST(Metrics, SeriesAreSaneAfterStreaming) {
  TestServer t;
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

  const std::string response = http_get(t.metrics_port(), "/metrics");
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

}  // namespace
}  // namespace motion::test
