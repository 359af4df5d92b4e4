#pragma once
// Prometheus metrics of the server (prometheus-cpp). Naming: motion_*, `_total` counters,
// `_seconds` histograms with buckets around 1/120..1/30 s; no per-session labels.
#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/operations/process_metrics.h"

namespace motion::server {

class Metrics {
  std::shared_ptr<prometheus::Registry> registry_;  // first: the families below live in it

 public:
  Metrics();
  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }
  // What /metrics serves: the registry, then the process metrics.
  std::vector<std::shared_ptr<const prometheus::Collectable>> collectables() const {
    return {registry_, process_};
  }

  void session_started();
  void session_ended(const std::string& reason);
  void rpc_finished(const std::string& method, const std::string& code);
  // Marks `version` loaded (info gauge 1) with its variant; `active` as a label.
  void model_loaded(const std::string& version, const std::string& variant);
  void model_unloaded(const std::string& version);
  void model_activated(const std::string& version);

  prometheus::Gauge& sessions_active;
  prometheus::Counter& frames_generated;
  prometheus::Counter& frames_dropped;
  prometheus::Counter& generate_sequences;
  prometheus::Histogram& step_seconds;         // one batched generator step
  prometheus::Histogram& batch_size;           // sessions per step
  prometheus::Histogram& queue_delay_seconds;  // due (or ready) -> its batch starts
  prometheus::Histogram& frame_lateness_seconds;  // paced frames: due -> handed to transport
  prometheus::Histogram& control_latency_seconds;  // set_control -> its first frame handed on

 private:
  void refresh_model_info_locked();

  std::shared_ptr<ProcessMetrics> process_ = std::make_shared<ProcessMetrics>();
  prometheus::Family<prometheus::Counter>& started_;
  prometheus::Family<prometheus::Counter>& ended_;
  prometheus::Family<prometheus::Counter>& rpcs_;
  prometheus::Family<prometheus::Gauge>& model_info_;
  std::mutex mu_;
  std::map<std::string, std::string> variants_;  // loaded version -> variant
  std::string active_;
  std::map<std::string, prometheus::Gauge*> info_gauges_;
};

}  // namespace motion::server
