#pragma once
// What the service handlers share: config, metrics, registry, scheduler, live sessions, the
// admin check.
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

}  // namespace motion::server
