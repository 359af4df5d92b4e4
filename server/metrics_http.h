#pragma once
// A minimal HTTP/1.0 endpoint serving GET /metrics in the Prometheus text format (prometheus-cpp's
// TextSerializer). We do not use prometheus-cpp's Exposer: its civetweb fails to start threads
// ("Cannot create threads: error 0") in any process that links libtorch, which motion-server
// must. One thread, one connection at a time, short socket timeouts: scrapes are tiny.
#include <atomic>
#include <memory>
#include <string>
#include <thread>

namespace prometheus {
class Registry;
}

namespace motion::server {

class MetricsEndpoint {
 public:
  // `address` is HOST:PORT (IPv4 host, "localhost" or empty for all interfaces; port 0 = any).
  // Throws InvalidArgument when it cannot listen.
  MetricsEndpoint(const std::string& address, std::shared_ptr<prometheus::Registry> registry);
  ~MetricsEndpoint();
  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;
  int port() const { return port_; }

 private:
  void serve();
  void answer(int client);

  std::shared_ptr<prometheus::Registry> registry_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace motion::server
