#pragma once
// motion-server as a library: gRPC services, health, reflection, the scheduler, the registry
// and the Prometheus exposer, with a graceful shutdown.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <mutex>

#include "server/engine/registry.h"
#include "server/engine/scheduler.h"
#include "server/engine/session_manager.h"
#include "server/jobs/job_manager.h"
#include "server/operations/config.h"
#include "server/operations/metrics.h"
#include "server/operations/metrics_http.h"
#include "server/transport/health_service.h"
#include "server/transport/jobs_service.h"
#include "server/transport/runtime.h"
#include "server/transport/services.h"
#include "server/transport/token_auth.h"

namespace motion::server {

class MotionServer {
 public:
  explicit MotionServer(ServerConfig config);
  ~MotionServer();
  MotionServer(const MotionServer&) = delete;
  MotionServer& operator=(const MotionServer&) = delete;

  // listen() then serve().
  void start();
  // Listens (health NOT_SERVING, new calls UNAVAILABLE) and starts the metrics exposer.
  // Throws InvalidArgument on an address that cannot be bound.
  void listen();
  // Loads and warms up the default model, then accepts calls and reports SERVING. Throws
  // NotFound / FailedPrecondition when the default model is missing or does not load.
  void serve();
  // The bound gRPC port (useful with port 0).
  int port() const { return port_; }
  // The bound metrics port (0 when metrics are off).
  int metrics_port() const { return endpoint_ ? endpoint_->port() : 0; }
  // NOT_SERVING first, then new calls get UNAVAILABLE, live streams get SessionEnd(SHUTDOWN)
  // and UNAVAILABLE, running jobs are stopped (INTERRUPTED, after their checkpoint), other calls
  // get until `deadline` to finish. Idempotent.
  void shutdown(std::chrono::duration<double> deadline);
  // Blocks until shutdown() has completed.
  void wait();

  const ServerConfig& config() const { return config_; }
  Metrics& metrics() { return metrics_; }
  ModelRegistry& registry() { return registry_; }
  SessionManager& sessions() { return sessions_; }
  Scheduler& scheduler() { return scheduler_; }
  JobManager* jobs() { return jobs_.get(); }

 private:
  const ServerConfig config_;
  Metrics metrics_;
  ModelRegistry registry_;
  Scheduler scheduler_;
  SessionManager sessions_;
  TokenAuth admin_;
  TokenAuth streaming_auth_;
  std::unique_ptr<JobManager> jobs_;  // null when jobs are off (no state_dir)
  Runtime runtime_;
  HealthService health_;
  MotionSynthesisService motion_service_;
  ModelsService models_service_;
  JobsService jobs_service_;
  std::unique_ptr<MetricsEndpoint> endpoint_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::mutex shutdown_mu_;
  bool shut_down_ = false;
};

}  // namespace motion::server
