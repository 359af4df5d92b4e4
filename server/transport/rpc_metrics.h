#pragma once
// A server interceptor that counts every finished RPC by method and status code.
#include <grpcpp/support/server_interceptor.h>

#include "server/operations/metrics.h"

namespace motion::server {

class RpcMetricsFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit RpcMetricsFactory(Metrics& metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override;

 private:
  Metrics& metrics_;
};

}  // namespace motion::server
