// Graceful shutdown with active streams: each gets SessionEnd(SHUTDOWN) and UNAVAILABLE (not
// the deadline's cancellation) after the frames it was sent; new calls are refused while it
// drains. How long it takes is for benchmarks.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <limits>
#include <thread>

#include "server/transport/stream_call.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

TEST(Shutdown, ActiveStreamsEndCleanly) {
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
  ASSERT_TRUE(eventually([&] {
    const auto calls = t.server().sessions().all();
    return calls.size() == kStreams &&
           std::all_of(calls.begin(), calls.end(), [](auto& c) { return c->stats().frames_sent > 0; });
  }));
  t.server().shutdown(std::chrono::seconds(3));
  for (auto& th : threads) th.join();
  for (int i = 0; i < kStreams; ++i) {
    EXPECT_EQ(results[i].status.error_code(), grpc::StatusCode::UNAVAILABLE) << i;
    EXPECT_EQ(results[i].end.reason(), v1::END_REASON_SHUTDOWN) << i;
    EXPECT_GT(results[i].frames.size(), 0u);
    EXPECT_EQ(results[i].end.frames(), static_cast<int64_t>(results[i].frames.size())) << i;
  }
  EXPECT_EQ(t.server().sessions().size(), 0u);
}

// While shutdown waits for an in-flight call (a Generate whose reader never reads, so its
// sequence cannot be written), new calls get UNAVAILABLE; the deadline then ends the Generate.
TEST(Shutdown, NewCallsAreRefusedWhileItDrains) {
  TestServer t;
  // The client's HTTP/2 window stays at its initial 64 KB (no BDP probing, which otherwise grows
  // it to megabytes and let the whole reply sit in the transport: the drain then ended at once,
  // before a refused call was seen, in about 1 of 4 runs).
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(std::numeric_limits<int>::max());
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 64 * 1024);
  auto stub = v1::MotionSynthesis::NewStub(
      grpc::CreateCustomChannel(t.address(), grpc::InsecureChannelCredentials(), args));
  grpc::ClientContext gctx;
  v1::GenerateRequest req;
  req.set_count(1);
  req.set_frames(4000);  // ~1.6 MB in one message: far more than that window
  auto generate = stub->Generate(&gctx, req);
  ASSERT_TRUE(eventually([&] {
    const std::string m = http_get(t.metrics_port(), "/metrics");
    return sample(m, "motion_generate_sequences_total") == 1;  // complete, being written
  }));
  std::atomic<bool> drained{false};
  std::thread stopper([&] {
    t.server().shutdown(std::chrono::seconds(5));
    drained = true;
  });
  v1::OpenSession open;
  open.set_max_frames(1);
  ASSERT_TRUE(eventually([&] {
    return run_stream(t.channel(), open).status.error_code() == grpc::StatusCode::UNAVAILABLE;
  }));
  EXPECT_FALSE(drained) << "refused only after the shutdown had finished";
  gctx.TryCancel();
  stopper.join();
  generate->Finish();
}

}  // namespace
}  // namespace motion::test
