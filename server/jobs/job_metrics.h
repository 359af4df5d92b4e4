#pragma once
// Prometheus metrics of the jobs, in the server's registry: jobs by kind and state, starts and
// ends by result, durations, and the progress of running jobs (no per-job labels).
#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <string>
#include <vector>

#include "motion/v1/jobs.pb.h"

namespace motion::server {

class JobMetrics {
 public:
  explicit JobMetrics(prometheus::Registry& registry);
  // Recomputes the gauges from every job (called on each change, under the manager's lock).
  void refresh(const std::vector<const v1::Job*>& jobs);
  void started(v1::JobKind kind);
  // `job` has just reached a terminal state after running for `seconds`.
  void ended(const v1::Job& job, double seconds);

 private:
  prometheus::Family<prometheus::Gauge>& jobs_;
  prometheus::Family<prometheus::Counter>& starts_;
  prometheus::Family<prometheus::Counter>& ends_;
  prometheus::Family<prometheus::Histogram>& duration_;
  prometheus::Family<prometheus::Gauge>& progress_;
};

// "training" / "evaluation", "queued" / "running" / ... for labels and logs.
std::string kind_name(v1::JobKind kind);
std::string state_name(v1::JobState state);

}  // namespace motion::server
