#pragma once
// Reads one sample from a Prometheus /metrics endpoint over plain HTTP (motion-bench reads the
// server's process_cpu_seconds_total before and after a run).
#include <string>

namespace motion::client {

// GET http://`address`/metrics (HOST:PORT, IPv4 or localhost) and the value of the first sample
// line of `series` (a name, optionally with its labels). Throws std::runtime_error naming the
// address when it cannot connect, the reply is not 200, or the series is missing.
double scrape_sample(const std::string& address, const std::string& series);

}  // namespace motion::client
