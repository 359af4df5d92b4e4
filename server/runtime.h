#pragma once
// What the service handlers share: config, metrics, registry, scheduler, live sessions.
#include <atomic>

#include "server/config.h"
#include "server/metrics.h"
#include "server/registry.h"
#include "server/scheduler.h"
#include "server/session_manager.h"

namespace motion::server {

struct Runtime {
  const ServerConfig& config;
  Metrics& metrics;
  ModelRegistry& registry;
  Scheduler& scheduler;
  SessionManager& sessions;
  std::atomic<bool> accepting{false};  // a model is ready and we are not shutting down
};

}  // namespace motion::server
