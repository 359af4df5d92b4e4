#include "server/transport/rpc_metrics.h"

#include "server/transport/status.h"

namespace motion::server {

void count_rpc(Metrics& metrics, const std::string& method, const grpc::Status& status) {
  metrics.rpc_finished(method, status_code_name(status.error_code()));
}

namespace {

class RpcMetricsInterceptor : public grpc::experimental::Interceptor {
 public:
  RpcMetricsInterceptor(Metrics& metrics, std::string method)
      : metrics_(metrics), method_(std::move(method)) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS))
      count_rpc(metrics_, method_, methods->GetSendStatus());
    methods->Proceed();
  }

 private:
  Metrics& metrics_;
  std::string method_;
};

}  // namespace

grpc::experimental::Interceptor* RpcMetricsFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  // "/motion.v1.Models/List" -> "motion.v1.Models/List"
  std::string method = info->method() ? info->method() : "unknown";
  if (!method.empty() && method[0] == '/') method.erase(0, 1);
  if (method == kStreamMethod || method == kStreamGroupMethod || method == kGenerateMethod)
    return nullptr;  // they count themselves
  return new RpcMetricsInterceptor(metrics_, std::move(method));
}

}  // namespace motion::server
