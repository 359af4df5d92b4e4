// /metrics over real HTTP after streaming: the series exist and their values add up.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <regex>
#include <sstream>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

std::string http_get(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return "";
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
  (void)!write(fd, req.data(), req.size());
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = read(fd, buf, sizeof buf)) > 0;) out.append(buf, static_cast<size_t>(n));
  close(fd);
  return out;
}

// The value of the first sample line that starts with `series` (name plus labels).
double sample(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(series, 0) == 0 && line.size() > series.size() &&
        (line[series.size()] == ' ' || line[series.size()] == '{'))
      return std::stod(line.substr(line.rfind(' ') + 1));
  ADD_FAILURE() << "no series " << series;
  return -1;
}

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
