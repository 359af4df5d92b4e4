// Models.List / Get / Activate, and a hot swap while streams run.
#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "server/transport/stream_call.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

grpc::Status activate(TestServer& t, const std::string& version, v1::ActivateModelResponse* resp = nullptr) {
  auto stub = v1::Models::NewStub(t.channel());
  grpc::ClientContext ctx;
  v1::ActivateModelRequest req;
  req.set_version(version);
  v1::ActivateModelResponse ignored;
  return stub->Activate(&ctx, req, resp ? resp : &ignored);
}

// A new session on the active version streams `active_dir`'s network, not `other_dir`'s: its
// frames equal a direct run of the one and differ clearly from the other's.
void expect_new_sessions_run(TestServer& t, const std::string& version, const std::string& active_dir,
                             const std::string& other_dir) {
  v1::OpenSession open;
  open.set_rng_seed(12);
  open.set_max_frames(5);
  const StreamResult s = run_stream(t.channel(), open);
  ASSERT_TRUE(s.status.ok()) << s.status.error_message();
  EXPECT_EQ(s.header.model_version(), version);
  ASSERT_EQ(s.frames.size(), 5u);
  const StyleMode style = from_proto(s.header.style());
  const auto want = direct_frames(*load_native_generator(active_dir), Seed{}, 12, 1, style, OutputFormat::kChannels, 5);
  const auto other = direct_frames(*load_native_generator(other_dir), Seed{}, 12, 1, style, OutputFormat::kChannels, 5);
  for (int f = 1; f < 5; ++f) {  // frame 0 is the seed pose, the same for both networks
    EXPECT_LT(max_abs_diff(s.frames[f], want[f]), kChannelTolerance) << "frame " << f;
    EXPECT_GT(max_abs_diff(s.frames[f], other[f]), 100 * kChannelTolerance)
        << "frame " << f << " is what the other version gives";
  }
}

TEST(Models, ListGetActivate) {
  TestServer t;
  ASSERT_NO_FATAL_FAILURE(use_tiny_model(t.root() / "v2"));  // a network of its own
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
    EXPECT_EQ(resp.summary().version(), "v1");
    // What the server says against what the checkpoint on disk holds.
    std::ifstream in(default_model_dir() + "/manifest.json");
    const auto manifest = nlohmann::json::parse(in);
    EXPECT_EQ(resp.summary().variant(), manifest.at("variant").get<std::string>());
    EXPECT_EQ(resp.summary().fps(), manifest.at("fps").get<double>());
    EXPECT_EQ(resp.default_style(), manifest.at("default_style") == "ones" ? v1::STYLE_MODE_ONES
                                                                             : v1::STYLE_MODE_CURRENT);
    EXPECT_EQ(std::vector<std::string>(resp.skeleton().channel_names().begin(),
                                       resp.skeleton().channel_names().end()),
              manifest.at("channels").get<std::vector<std::string>>());
    EXPECT_EQ(std::vector<std::string>(resp.feature_names().begin(), resp.feature_names().end()),
              manifest.at("features").at("names").get<std::vector<std::string>>());
    EXPECT_EQ(resp.skeleton().bvh_hierarchy(), manifest.at("bvh_hierarchy").get<std::string>());
    const auto& seeds = manifest.at("seeds");
    ASSERT_EQ(static_cast<size_t>(resp.seed_trials_size()), seeds.size());
    for (size_t i = 0; i < seeds.size(); ++i) {
      EXPECT_EQ(resp.seed_trials(static_cast<int>(i)).trial(), seeds[i].at("trial").get<std::string>());
      EXPECT_EQ(resp.seed_trials(static_cast<int>(i)).frames(), seeds[i].at("frames").get<int>());
    }
  }
  for (const char* bad : {"nope", ""}) {
    const auto status = activate(t, bad);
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
    v1::ActivateModelResponse resp;
    ASSERT_TRUE(activate(t, "v2", &resp).ok());
    EXPECT_EQ(resp.previous_version(), "v1");
    EXPECT_EQ(resp.model().summary().version(), "v2");
    EXPECT_TRUE(resp.model().summary().active());
  }
  expect_new_sessions_run(t, "v2", (t.root() / "v2").string(), default_model_dir());
}

TEST(Models, BrokenVersionIsFailedPrecondition) {
  TestServer t;
  std::filesystem::create_directory(t.root() / "broken");
  { std::ofstream(t.root() / "broken" / "manifest.json") << "{ not json"; }
  const auto status = activate(t, "broken");
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << status.error_message();
  EXPECT_EQ(t.server().registry().active()->version, "v1");
}

// The server runs the native engine only: a checkpoint without its weights.native (written
// before motion-train exported one) is refused with the file and the command that writes it.
TEST(Models, VersionWithoutNativeWeightsNamesTheExport) {
  TestServer t;
  const auto dir = t.root() / "torch-only";
  std::filesystem::create_directory(dir);
  // A model without a projector (filters.projection 0) has no projection.native.
  for (const char* file : {"manifest.json", "weights.pt", "projection.native"})
    if (std::filesystem::exists(default_model_dir() + "/" + file))
      std::filesystem::copy_file(default_model_dir() + "/" + file, dir / file);
  const auto status = activate(t, "torch-only");
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << status.error_message();
  EXPECT_NE(status.error_message().find((dir / "weights.native").string() + ": missing"),
            std::string::npos) << status.error_message();
  EXPECT_NE(status.error_message().find("motion-train export " + dir.string()), std::string::npos)
      << status.error_message();
  EXPECT_EQ(t.server().registry().active()->version, "v1");
}

// The root is rescanned on every List: a version copied in at run time appears; the evaluator
// (a manifest without "variant") never does.
TEST(Models, ListSeesNewVersionsAndSkipsTheEvaluator) {
  TestServer t;
  std::filesystem::create_directory_symlink(MOTION_SOURCE_DIR "/models/evaluator", t.root() / "evaluator");
  auto stub = v1::Models::NewStub(t.channel());
  auto versions = [&] {
    grpc::ClientContext ctx;
    v1::ListModelsResponse resp;
    EXPECT_TRUE(stub->List(&ctx, {}, &resp).ok());
    std::vector<std::string> out;
    for (const auto& m : resp.models()) out.push_back(m.version());
    return out;
  };
  EXPECT_EQ(versions(), (std::vector<std::string>{"v1", "v2"}));
  std::filesystem::copy(default_model_dir(), t.root() / "v3");
  EXPECT_EQ(versions(), (std::vector<std::string>{"v1", "v2", "v3"}));
  grpc::ClientContext ctx;
  v1::GetModelRequest req;
  req.set_version("evaluator");
  v1::ModelDetail detail;
  EXPECT_EQ(stub->Get(&ctx, req, &detail).error_code(), grpc::StatusCode::NOT_FOUND);
}

// After an Activate the scrape says which version is active, and counts the Models calls.
TEST(Models, ActivateShowsInModelInfoAndRpcCounts) {
  TestServer t;
  ASSERT_NO_FATAL_FAILURE(use_tiny_model(t.root() / "v2"));
  ASSERT_TRUE(activate(t, "v2").ok());
  expect_new_sessions_run(t, "v2", (t.root() / "v2").string(), default_model_dir());
  auto stub = v1::Models::NewStub(t.channel());
  grpc::ClientContext lctx;
  v1::ListModelsResponse list;
  ASSERT_TRUE(stub->List(&lctx, {}, &list).ok());
  const std::string m = http_get(t.metrics_port(), "/metrics");
  EXPECT_EQ(sample(m, "motion_model_info{active=\"true\",variant=\"adain\",version=\"v2\"}"), 1) << m;
  // v1, no longer active and held by no session, is unloaded: no series says it is active.
  EXPECT_EQ(m.find("active=\"true\",variant=\"adain\",version=\"v1\""), std::string::npos) << m;
  EXPECT_EQ(sample(m, "motion_rpcs_total{code=\"OK\",method=\"motion.v1.Models/Activate\"}"), 1);
  EXPECT_EQ(sample(m, "motion_rpcs_total{code=\"OK\",method=\"motion.v1.Models/List\"}"), 1);
}

// Streams opened before an Activate keep their version and its network; new ones get the new
// one. v2 is a different network, so each stream's frames are compared with a direct run of
// the checkpoint it should be using.
TEST(Models, HotSwapWhileStreamsRun) {
  TestServer t;
  ASSERT_NO_FATAL_FAILURE(use_tiny_model(t.root() / "v2"));
  auto v1_direct = load_native_generator(default_model_dir());

  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext old_ctx;
  auto old_stream = stub->Stream(&old_ctx);
  v1::OpenSession open;  // unpaced: flow control never drops, so any gap would be a bug
  open.set_rng_seed(11);
  old_stream->Write(open_request(open));
  v1::StreamResponse msg;
  ASSERT_TRUE(old_stream->Read(&msg));
  ASSERT_EQ(msg.header().model_version(), "v1");
  const std::string old_id = msg.header().session_id();
  const StyleMode old_style = from_proto(msg.header().style());

  std::mutex mu;
  std::vector<v1::Frame> old_frames;
  std::atomic<int64_t> last_index{-1};
  std::thread reader([&] {
    v1::StreamResponse m;
    while (old_stream->Read(&m))
      if (m.has_frame()) {
        std::lock_guard<std::mutex> lock(mu);
        old_frames.push_back(m.frame());
        last_index = m.frame().index();
      }
  });
  ASSERT_TRUE(eventually([&] { return last_index >= 5; }));

  ASSERT_TRUE(activate(t, "v2").ok());
  expect_new_sessions_run(t, "v2", (t.root() / "v2").string(), default_model_dir());

  auto models = v1::Models::NewStub(t.channel());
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
  // Every frame of the old stream, before and after the swap, is v1's, with no gap.
  const auto old_want = direct_frames(*v1_direct, Seed{}, 11, 1, old_style, OutputFormat::kChannels,
                                      static_cast<int>(old_frames.size()));
  for (size_t i = 0; i < old_frames.size(); ++i) {
    ASSERT_EQ(old_frames[i].index(), static_cast<int64_t>(i));
    EXPECT_LT(max_abs_diff(old_frames[i], old_want[i]), kChannelTolerance) << "frame " << i;
  }
}

}  // namespace
}  // namespace motion::test
