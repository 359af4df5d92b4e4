#pragma once
// What the service handlers share: config, metrics, registry, scheduler, live sessions, the
// admin check.
#include <atomic>

#include "server/token_auth.h"
#include "server/config.h"
#include "server/metrics.h"
#include "server/registry.h"
#include "server/scheduler.h"
#include "server/session_manager.h"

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
