// Who may call what, over real gRPC channels (server/transport/token_auth.h): without an admin
// token, admin RPCs are served to loopback peers only, so a call over this machine's own
// non-loopback address is refused; StreamGroup honours the stream token as Stream and Generate
// do (jobs_test.cpp).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>

#include <chrono>
#include <fstream>
#include <tuple>
#include <utility>

#include "motion/v1/jobs.grpc.pb.h"
#include "tests/server/test_server.h"
#include "tests/temp_path.h"

namespace motion::test {
namespace {

// An IPv4 address of an interface of this machine that is up and not loopback; "" if none.
std::string non_loopback_address() {
  ifaddrs* all = nullptr;
  if (getifaddrs(&all) != 0) return "";
  std::string found;
  for (const ifaddrs* a = all; a != nullptr && found.empty(); a = a->ifa_next)
    if (a->ifa_addr != nullptr && a->ifa_addr->sa_family == AF_INET && (a->ifa_flags & IFF_UP) &&
        !(a->ifa_flags & IFF_LOOPBACK)) {
      char text[INET_ADDRSTRLEN];
      inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr, text, sizeof text);
      found = text;
    }
  freeifaddrs(all);
  return found;
}

grpc::Status activate(const std::shared_ptr<grpc::Channel>& channel, const std::string& version) {
  grpc::ClientContext ctx;
  v1::ActivateModelRequest req;
  req.set_version(version);
  v1::ActivateModelResponse resp;
  return v1::Models::NewStub(channel)->Activate(&ctx, req, &resp);
}

TEST(Auth, AdminCallsWithoutATokenAreRefusedToANonLoopbackPeer) {
  const std::string host = non_loopback_address();
  if (host.empty()) GTEST_SKIP() << "this machine has no non-loopback IPv4 interface to call from";
  TestServer t([](server::ServerConfig& c) { c.listen = "0.0.0.0:0"; });
  const auto remote = grpc::CreateChannel(host + ":" + std::to_string(t.server().port()),
                                          grpc::InsecureChannelCredentials());
  const grpc::Status refused = activate(remote, "v2");
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::PERMISSION_DENIED) << refused.error_message();
  EXPECT_NE(refused.error_message().find("loopback clients only"), std::string::npos) << refused.error_message();
  EXPECT_EQ(t.server().registry().active()->version, "v1");
  {
    grpc::ClientContext ctx;
    v1::ListJobsResponse jobs;
    const grpc::Status s = v1::Jobs::NewStub(remote)->List(&ctx, {}, &jobs);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED) << s.error_message();
  }
  // Streaming stays open to that peer, and the same admin call over loopback is served.
  v1::OpenSession open;
  open.set_max_frames(2);
  const StreamResult stream = run_stream(remote, open);
  EXPECT_TRUE(stream.status.ok()) << stream.status.error_message();
  EXPECT_EQ(stream.frames.size(), 2u);
  EXPECT_TRUE(activate(t.channel(), "v2").ok());
  EXPECT_EQ(t.server().registry().active()->version, "v2");
}

// One session of `frames` frames on a StreamGroup call with `token` ("": none); the frames that
// arrived and the call's status.
std::pair<int, grpc::Status> group_call(const std::shared_ptr<grpc::Channel>& channel,
                                        const std::string& token, int frames) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));  // hang guard
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  auto stream = v1::MotionSynthesis::NewStub(channel)->StreamGroup(&ctx);
  v1::GroupRequest req;
  auto* c = req.add_commands();
  c->set_key(1);
  c->mutable_command()->mutable_open()->set_max_frames(frames);
  stream->Write(req);
  int got = 0;
  bool ended = false;
  for (v1::GroupResponse msg; !ended && stream->Read(&msg);)
    for (const auto& e : msg.events()) {
      got += e.has_frame();
      ended = ended || e.has_end() || e.has_error();
    }
  stream->WritesDone();
  for (v1::GroupResponse msg; stream->Read(&msg);) {
  }
  return {got, stream->Finish()};
}

TEST(Auth, StreamGroupHonoursTheStreamToken) {
  const auto token_file = temp_path("auth-stream-token");
  std::ofstream(token_file) << "stream-secret\n";
  TestServer t([&](server::ServerConfig& c) { c.stream_token_file = token_file.string(); });
  auto [frames, status] = group_call(t.channel(), "", 3);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << status.error_message();
  EXPECT_EQ(frames, 0);
  std::tie(frames, status) = group_call(t.channel(), "wrong", 3);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::PERMISSION_DENIED) << status.error_message();
  EXPECT_EQ(frames, 0);
  std::tie(frames, status) = group_call(t.channel(), "stream-secret", 3);
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(frames, 3);
}

}  // namespace
}  // namespace motion::test
