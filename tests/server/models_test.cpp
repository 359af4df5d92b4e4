// Models.List / Get / Activate, and a hot swap while streams run.
#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <thread>

#include "server/stream_call.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

TEST(Models, ListGetActivate) {
  TestServer t;
  auto stub = v1::Models::NewStub(t.channel());
  {
    grpc::ClientContext ctx;
    v1::ListModelsResponse resp;
    ASSERT_TRUE(stub->List(&ctx, {}, &resp).ok());
    ASSERT_EQ(resp.models_size(), 2);
    EXPECT_EQ(resp.active_version(), "v1");
    EXPECT_EQ(resp.models(0).version(), "v1");
    EXPECT_TRUE(resp.models(0).active());
    EXPECT_TRUE(resp.models(0).loaded());
    EXPECT_FALSE(resp.models(0).variant().empty());
    EXPECT_EQ(resp.models(1).version(), "v2");
    EXPECT_FALSE(resp.models(1).active());
    EXPECT_FALSE(resp.models(1).loaded());
  }
  {
    grpc::ClientContext ctx;
    v1::GetModelRequest req;  // empty = active
    v1::ModelDetail resp;
    ASSERT_TRUE(stub->Get(&ctx, req, &resp).ok());
    const auto& info = t.server().registry().get("v1")->info();
    EXPECT_EQ(resp.summary().version(), "v1");
    EXPECT_EQ(static_cast<size_t>(resp.skeleton().channel_names_size()), info.channel_names.size());
    EXPECT_EQ(static_cast<size_t>(resp.feature_names_size()), info.feature_names.size());
    EXPECT_EQ(static_cast<size_t>(resp.seed_trials_size()), info.seed_trials.size());
  }
  for (const char* bad : {"nope", ""}) {
    grpc::ClientContext ctx;
    v1::ActivateModelRequest req;
    req.set_version(bad);
    v1::ActivateModelResponse resp;
    const auto status = stub->Activate(&ctx, req, &resp);
    EXPECT_EQ(status.error_code(), *bad ? grpc::StatusCode::NOT_FOUND : grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(status.error_message().find("version"), std::string::npos);
  }
  {
    grpc::ClientContext ctx;
    v1::GetModelRequest req;
    req.set_version("nope");
    v1::ModelDetail resp;
    EXPECT_EQ(stub->Get(&ctx, req, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
  }
  {
    grpc::ClientContext ctx;
    v1::ActivateModelRequest req;
    req.set_version("v2");
    v1::ActivateModelResponse resp;
    ASSERT_TRUE(stub->Activate(&ctx, req, &resp).ok());
    EXPECT_EQ(resp.previous_version(), "v1");
    EXPECT_EQ(resp.model().summary().version(), "v2");
    EXPECT_TRUE(resp.model().summary().active());
  }
}

TEST(Models, BrokenVersionIsFailedPrecondition) {
  TestServer t;
  std::filesystem::create_directory(t.root() / "broken");
  { std::ofstream(t.root() / "broken" / "manifest.json") << "{ not json"; }
  auto stub = v1::Models::NewStub(t.channel());
  grpc::ClientContext ctx;
  v1::ActivateModelRequest req;
  req.set_version("broken");
  v1::ActivateModelResponse resp;
  const auto status = stub->Activate(&ctx, req, &resp);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << status.error_message();
  EXPECT_EQ(t.server().registry().active()->version, "v1");
}

// Streams opened before an Activate keep their version; new ones get the new one.
TEST(Models, HotSwapWhileStreamsRun) {
  TestServer t;
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext old_ctx;
  auto old_stream = stub->Stream(&old_ctx);
  v1::OpenSession open;  // unpaced: flow control never drops, so any gap would be a bug
  old_stream->Write(open_request(open));
  v1::StreamResponse msg;
  ASSERT_TRUE(old_stream->Read(&msg));
  ASSERT_EQ(msg.header().model_version(), "v1");
  const std::string old_id = msg.header().session_id();

  std::atomic<int64_t> last_index{-1};
  std::atomic<bool> gap{false};
  std::thread reader([&] {
    v1::StreamResponse m;
    while (old_stream->Read(&m))
      if (m.has_frame()) {
        if (m.frame().index() != last_index + 1) gap = true;
        last_index = m.frame().index();
      }
  });
  ASSERT_TRUE(eventually([&] { return last_index >= 5; }));

  auto models = v1::Models::NewStub(t.channel());
  grpc::ClientContext actx;
  v1::ActivateModelRequest req;
  req.set_version("v2");
  v1::ActivateModelResponse resp;
  ASSERT_TRUE(models->Activate(&actx, req, &resp).ok());

  open.set_max_frames(5);
  const StreamResult fresh = run_stream(t.channel(), open);
  ASSERT_TRUE(fresh.status.ok());
  EXPECT_EQ(fresh.header.model_version(), "v2");
  EXPECT_EQ(fresh.frames.size(), 5u);

  const int64_t seen = last_index;
  ASSERT_TRUE(eventually([&] { return last_index >= seen + 5; }));  // the old stream goes on
  auto call = t.server().sessions().find(old_id);
  ASSERT_TRUE(call);
  EXPECT_EQ(call->stats().model_version, "v1");
  EXPECT_EQ(t.server().registry().get("v1")->sessions.load(), 1);
  {
    grpc::ClientContext ctx;
    v1::ListModelsResponse list;
    ASSERT_TRUE(models->List(&ctx, {}, &list).ok());
    EXPECT_EQ(list.active_version(), "v2");
    EXPECT_TRUE(list.models(0).loaded());  // v1 stays loaded while its stream runs
    EXPECT_EQ(list.models(0).sessions(), 1);
  }
  v1::StreamRequest stop;
  stop.mutable_stop();
  old_stream->Write(stop);
  old_stream->WritesDone();
  reader.join();
  EXPECT_TRUE(old_stream->Finish().ok());
  EXPECT_FALSE(gap);
}

}  // namespace
}  // namespace motion::test
