#pragma once
// The standard process metrics of Prometheus client libraries (process_cpu_seconds_total,
// process_resident_memory_bytes, process_open_fds, ...), read from /proc/self at each scrape.
// prometheus-cpp has none of its own; the names and meanings follow the Go and Python clients,
// so dashboards and motion-bench read this server like any other process.
#include <prometheus/collectable.h>
#include <prometheus/metric_family.h>

#include <vector>

namespace motion::server {

class ProcessMetrics : public prometheus::Collectable {
 public:
  ProcessMetrics();
  // Families whose file fails to read are left out (never a made-up value).
  std::vector<prometheus::MetricFamily> Collect() const override;

 private:
  double start_time_seconds_ = 0;  // Unix time, computed once: it cannot change
};

}  // namespace motion::server
