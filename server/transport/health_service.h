#pragma once
// grpc.health.v1.Health, our own implementation (gRPC's built-in one starts out SERVING): the
// server is NOT_SERVING until a model is loaded and warmed up, and NOT_SERVING first on
// shutdown. Known service names: "" (the server), motion.v1.MotionSynthesis, motion.v1.Models.
#include <grpcpp/grpcpp.h>

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "grpc/health/v1/health.grpc.pb.h"

namespace motion::server {

class HealthService : public grpc::health::v1::Health::CallbackService {
 public:
  using Status = grpc::health::v1::HealthCheckResponse::ServingStatus;
  HealthService();
  void set_serving(bool serving);
  // Ends every Watch (server shutdown); later Watch calls end at once.
  void shutdown();

  grpc::ServerUnaryReactor* Check(grpc::CallbackServerContext* ctx,
                                  const grpc::health::v1::HealthCheckRequest* request,
                                  grpc::health::v1::HealthCheckResponse* response) override;
  grpc::ServerWriteReactor<grpc::health::v1::HealthCheckResponse>* Watch(
      grpc::CallbackServerContext* ctx,
      const grpc::health::v1::HealthCheckRequest* request) override;

  class Watcher;

 private:
  friend class Watcher;
  Status status_of(const std::string& service) const;  // under mu_
  void forget(Watcher* w);
  void notify(const std::function<void()>& change);

  mutable std::mutex mu_;
  std::set<std::string> services_;
  bool serving_ = false;
  bool shut_down_ = false;
  std::map<Watcher*, std::shared_ptr<Watcher>> watchers_;
};

}  // namespace motion::server
