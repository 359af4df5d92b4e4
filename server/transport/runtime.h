#pragma once
// What the service handlers share: config, metrics, registry, scheduler, live sessions, the
// admin check, and who may stream.
#include <grpcpp/support/status.h>

#include <atomic>

#include "server/engine/registry.h"
#include "server/engine/scheduler.h"
#include "server/engine/session_manager.h"
#include "server/operations/config.h"
#include "server/operations/metrics.h"
#include "server/transport/token_auth.h"

namespace motion::server {

class JobManager;

struct Runtime {
  const ServerConfig& config;
  Metrics& metrics;
  ModelRegistry& registry;
  Scheduler& scheduler;
  SessionManager& sessions;
  const TokenAuth& admin;      // Jobs, Models.Activate
  const TokenAuth& streaming;  // Stream, Generate
  const JobManager* jobs;  // null when jobs are off
  std::atomic<bool> accepting{false};  // a model is ready and we are not shutting down
};

// Whether a MotionSynthesis call may start: its streaming token, then a server that serves.
inline grpc::Status admit(const Runtime& rt, const grpc::ServerContextBase& ctx) {
  if (grpc::Status denied = rt.streaming.check(ctx); !denied.ok()) return denied;
  if (!rt.accepting.load())
    return {grpc::StatusCode::UNAVAILABLE, "server is not serving (starting or shutting down)"};
  return grpc::Status::OK;
}

}  // namespace motion::server
