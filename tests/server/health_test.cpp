// Health: NOT_SERVING until the model is ready, SERVING after, NOT_SERVING first on shutdown;
// server reflection lists the services.
#include <gtest/gtest.h>
#include <grpcpp/impl/codegen/client_context.h>
#include <grpcpp/support/byte_buffer.h>

#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

using grpc::health::v1::HealthCheckRequest;
using grpc::health::v1::HealthCheckResponse;

HealthCheckResponse::ServingStatus check(const std::shared_ptr<grpc::Channel>& channel,
                                         const std::string& service, grpc::Status* status = nullptr) {
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext ctx;
  HealthCheckRequest req;
  req.set_service(service);
  HealthCheckResponse resp;
  const grpc::Status s = stub->Check(&ctx, req, &resp);
  if (status) *status = s;
  return resp.status();
}

TEST(Health, NotServingUntilTheModelIsReadyThenServing) {
  TestServer t({}, /*start=*/false);
  t.server().listen();
  auto channel = t.channel();
  EXPECT_EQ(check(channel, ""), HealthCheckResponse::NOT_SERVING);
  EXPECT_EQ(check(channel, "motion.v1.MotionSynthesis"), HealthCheckResponse::NOT_SERVING);
  EXPECT_EQ(check(channel, "motion.v1.Models"), HealthCheckResponse::NOT_SERVING);
  v1::OpenSession open;
  open.set_max_frames(1);
  EXPECT_EQ(run_stream(channel, open).status.error_code(), grpc::StatusCode::UNAVAILABLE);

  // Watch sees the change to SERVING.
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext wctx;
  auto watch = stub->Watch(&wctx, HealthCheckRequest());
  HealthCheckResponse w;
  ASSERT_TRUE(watch->Read(&w));
  EXPECT_EQ(w.status(), HealthCheckResponse::NOT_SERVING);
  t.server().serve();
  ASSERT_TRUE(watch->Read(&w));
  EXPECT_EQ(w.status(), HealthCheckResponse::SERVING);
  for (const char* service : {"", "motion.v1.MotionSynthesis", "motion.v1.Models"})
    EXPECT_EQ(check(channel, service), HealthCheckResponse::SERVING) << service;
  EXPECT_TRUE(run_stream(channel, open).status.ok());

  grpc::Status status;
  check(channel, "no.such.Service", &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);

  std::thread stopper([&] { t.server().shutdown(std::chrono::seconds(2)); });
  ASSERT_TRUE(watch->Read(&w));
  EXPECT_EQ(w.status(), HealthCheckResponse::NOT_SERVING);
  while (watch->Read(&w)) {
  }
  watch->Finish();
  stopper.join();
}

// grpc.reflection.v1alpha list_services over a raw byte stream (the reflection protos are
// compiled into libgrpc++_reflection, not shipped as headers).
TEST(Reflection, ListsTheServices) {
  TestServer t;
  auto channel = t.channel();
  grpc::ClientContext ctx;
  const grpc::internal::RpcMethod method("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                                         grpc::internal::RpcMethod::BIDI_STREAMING);
  std::unique_ptr<grpc::ClientReaderWriter<grpc::ByteBuffer, grpc::ByteBuffer>> stream(
      grpc::internal::ClientReaderWriterFactory<grpc::ByteBuffer, grpc::ByteBuffer>::Create(
          channel.get(), method, &ctx));
  const char request[] = {0x3a, 0x00};  // field 7 (list_services) = ""
  grpc::Slice slice(request, sizeof request);
  grpc::ByteBuffer out(&slice, 1);
  ASSERT_TRUE(stream->Write(out));
  stream->WritesDone();
  grpc::ByteBuffer in;
  ASSERT_TRUE(stream->Read(&in));
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(in.Dump(&slices).ok());
  std::string bytes;
  for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  for (const char* service : {"motion.v1.MotionSynthesis", "motion.v1.Models", "grpc.health.v1.Health"})
    EXPECT_NE(bytes.find(service), std::string::npos) << service;
  while (stream->Read(&in)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

}  // namespace
}  // namespace motion::test
