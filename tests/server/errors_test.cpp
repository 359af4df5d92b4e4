// Every bad Stream request gets the right status code and a message naming the field.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

struct BadOpen {
  const char* name;
  std::function<void(v1::OpenSession&, const ModelInfo&)> edit;
  grpc::StatusCode code;
  const char* field;  // must appear in the message
};

class StreamErrors : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = new TestServer([](server::ServerConfig& c) {
      c.max_fps = 120;
      c.max_frames_per_session = 1000;
    });
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static TestServer* server_;
};
TestServer* StreamErrors::server_ = nullptr;

TEST_F(StreamErrors, BadOpenFieldsAreNamed) {
  using C = grpc::StatusCode;
  const std::vector<BadOpen> cases = {
      {"negative fps", [](auto& o, auto&) { o.set_fps(-1); }, C::INVALID_ARGUMENT, "open.fps"},
      {"NaN fps", [](auto& o, auto&) { o.set_fps(std::nan("")); }, C::INVALID_ARGUMENT, "open.fps"},
      {"fps above cap", [](auto& o, auto&) { o.set_fps(500); }, C::INVALID_ARGUMENT, "max_fps"},
      {"NaN noise", [](auto& o, auto&) { o.set_noise_scale(std::nanf("")); }, C::INVALID_ARGUMENT,
       "open.noise_scale"},
      {"huge noise", [](auto& o, auto&) { o.set_noise_scale(1e6f); }, C::INVALID_ARGUMENT,
       "open.noise_scale"},
      {"negative max_frames", [](auto& o, auto&) { o.set_max_frames(-5); }, C::INVALID_ARGUMENT,
       "open.max_frames"},
      {"absurd max_frames", [](auto& o, auto&) { o.set_max_frames(int64_t{1} << 60); },
       C::INVALID_ARGUMENT, "open.max_frames"},
      {"unknown format", [](auto& o, auto&) { o.set_format(static_cast<v1::OutputFormat>(99)); },
       C::INVALID_ARGUMENT, "open.format"},
      {"unknown style", [](auto& o, auto&) { o.set_style(static_cast<v1::StyleMode>(42)); },
       C::INVALID_ARGUMENT, "open.style"},
      {"unknown model", [](auto& o, auto&) { o.set_model_version("no-such-model"); }, C::NOT_FOUND,
       "open.model_version"},
      {"model path", [](auto& o, auto&) { o.set_model_version("../v1"); }, C::INVALID_ARGUMENT,
       "open.model_version"},
      {"unknown trial",
       [](auto& o, auto&) { o.mutable_seed()->mutable_dataset()->set_trial("99_99"); },
       C::NOT_FOUND, "open.seed.dataset.trial"},
      {"frame out of range",
       [](auto& o, const ModelInfo& info) {
         o.mutable_seed()->mutable_dataset()->set_trial(info.seed_trials.at(0));
         o.mutable_seed()->mutable_dataset()->set_frame(10000000);
       },
       C::INVALID_ARGUMENT, "open.seed.dataset.frame"},
      {"short pose", [](auto& o, auto&) { o.mutable_seed()->mutable_pose()->add_values(1); },
       C::INVALID_ARGUMENT, "open.seed.pose.values"},
      {"NaN in pose",
       [](auto& o, const ModelInfo& info) {
         auto* p = o.mutable_seed()->mutable_pose();
         for (size_t i = 0; i < info.channel_names.size(); ++i) p->add_values(i == 7 ? std::nan("") : 0);
       },
       C::INVALID_ARGUMENT, "open.seed.pose.values[7]"},
      {"huge value in pose (the generator's limit, checked where the field has its name)",
       [](auto& o, const ModelInfo& info) {
         auto* p = o.mutable_seed()->mutable_pose();
         for (size_t i = 0; i < info.channel_names.size(); ++i) p->add_values(i == 3 ? 1e7 : 0);
       },
       C::INVALID_ARGUMENT, "open.seed.pose.values[3]"},
      {"wrong previous pose",
       [](auto& o, const ModelInfo& info) {
         auto* p = o.mutable_seed()->mutable_pose();
         for (size_t i = 0; i < info.channel_names.size(); ++i) p->add_values(0);
         p->add_previous_values(0);
       },
       C::INVALID_ARGUMENT, "open.seed.pose.previous_values"},
  };
  const ModelInfo& info = server_->server().registry().get("v1")->info();
  auto channel = server_->channel();
  for (const auto& c : cases) {
    v1::OpenSession open;
    open.set_max_frames(2);
    c.edit(open, info);
    const grpc::Status status = stream_status(channel, {open_request(open)});
    EXPECT_EQ(status.error_code(), c.code) << c.name << ": " << status.error_message();
    EXPECT_NE(status.error_message().find(c.field), std::string::npos)
        << c.name << ": '" << status.error_message() << "' does not name " << c.field;
  }
  EXPECT_EQ(server_->server().sessions().size(), 0u);
}

TEST_F(StreamErrors, FirstMessageMustBeOpen) {
  v1::StreamRequest pause;
  pause.mutable_pause();
  grpc::Status status = stream_status(server_->channel(), {pause});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("first message must be open"), std::string::npos);
  status = stream_status(server_->channel(), {});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  status = stream_status(server_->channel(), {v1::StreamRequest()});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(StreamErrors, SecondOpenAndEmptyCommandsAreRejected) {
  v1::OpenSession open;
  grpc::Status status = stream_status(server_->channel(), {open_request(open), open_request(open)});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("already open"), std::string::npos);
  status = stream_status(server_->channel(), {open_request(open), v1::StreamRequest()});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("command"), std::string::npos);
  v1::StreamRequest noise;
  noise.mutable_set_noise_scale()->set_noise_scale(-1);
  status = stream_status(server_->channel(), {open_request(open), noise});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("set_noise_scale.noise_scale"), std::string::npos);
  v1::StreamRequest reseed;
  reseed.mutable_reseed()->mutable_seed()->mutable_dataset()->set_trial("nope");
  status = stream_status(server_->channel(), {open_request(open), reseed});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(status.error_message().find("reseed.seed.dataset.trial"), std::string::npos);
  EXPECT_TRUE(eventually([&] { return server_->server().sessions().size() == 0; }));
}

TEST(StreamCap, SessionCapIsResourceExhausted) {
  TestServer t([](server::ServerConfig& c) { c.max_sessions = 2; });
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>>> streams;
  v1::OpenSession open;
  open.set_fps(10);
  for (int i = 0; i < 2; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    streams.push_back(stub->Stream(contexts.back().get()));
    streams.back()->Write(open_request(open));
    v1::StreamResponse header;
    ASSERT_TRUE(streams.back()->Read(&header));
    ASSERT_TRUE(header.has_header());
  }
  const grpc::Status status = stream_status(t.channel(), {open_request(open)});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(status.error_message().find("session cap"), std::string::npos);
  for (auto& c : contexts) c->TryCancel();
  for (auto& s : streams) s->Finish();
  // Freed slots can be used again.
  EXPECT_TRUE(eventually([&] { return t.server().sessions().size() == 0; }));
  open.set_max_frames(2);
  EXPECT_TRUE(run_stream(t.channel(), open).status.ok());
}

}  // namespace
}  // namespace motion::test
