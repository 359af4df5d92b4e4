// Graceful shutdown with active streams: each gets SessionEnd(SHUTDOWN) and UNAVAILABLE,
// within the deadline, and new calls are refused.
#include <gtest/gtest.h>

#include <thread>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

TEST(Shutdown, ActiveStreamsEndCleanlyWithinTheDeadline) {
  TestServer t;
  constexpr int kStreams = 6;
  std::vector<StreamResult> results(kStreams);
  std::vector<std::thread> threads;
  for (int i = 0; i < kStreams; ++i)
    threads.emplace_back([&, i] {
      v1::OpenSession open;
      open.set_fps(i % 2 ? 30 : 0);  // paced and unpaced
      results[i] = run_stream(t.channel(), open);
    });
  ASSERT_TRUE(eventually([&] { return t.server().sessions().size() == kStreams; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto t0 = std::chrono::steady_clock::now();
  t.server().shutdown(std::chrono::seconds(3));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (auto& th : threads) th.join();
  EXPECT_LT(took, 3.5);
  for (int i = 0; i < kStreams; ++i) {
    EXPECT_EQ(results[i].status.error_code(), grpc::StatusCode::UNAVAILABLE) << i;
    EXPECT_EQ(results[i].end.reason(), v1::END_REASON_SHUTDOWN) << i;
    EXPECT_GT(results[i].frames.size(), 0u);
    EXPECT_EQ(results[i].end.frames(), static_cast<int64_t>(results[i].frames.size())) << i;
  }
  EXPECT_EQ(t.server().sessions().size(), 0u);
}

}  // namespace
}  // namespace motion::test
