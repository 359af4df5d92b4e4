#pragma once
// A server interceptor that counts every finished RPC by method and status code, except the three
// that write frames: an interceptor runs on every write of its call (1 us of a streamed frame's
// ~55, docs/PERFORMANCE.md "Stream and Generate count their own RPCs"), so Stream, StreamGroup
// and Generate count themselves when they finish (`count_rpc` from WriteQueue::on_finish).
#include <grpcpp/support/server_interceptor.h>

#include <string>

#include "server/operations/metrics.h"

namespace motion::server {

inline constexpr const char* kStreamMethod = "motion.v1.MotionSynthesis/Stream";
inline constexpr const char* kStreamGroupMethod = "motion.v1.MotionSynthesis/StreamGroup";
inline constexpr const char* kGenerateMethod = "motion.v1.MotionSynthesis/Generate";

// Counts one finished call of `method` by its status code (the interceptor and those three calls).
void count_rpc(Metrics& metrics, const std::string& method, const grpc::Status& status);

class RpcMetricsFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit RpcMetricsFactory(Metrics& metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override;

 private:
  Metrics& metrics_;
};

}  // namespace motion::server
