#pragma once
// GET /metrics in the Prometheus text format (prometheus-cpp's TextSerializer), served by GNU
// libmicrohttpd. Not prometheus-cpp's Exposer: its civetweb gives each connection one of its
// worker threads until the client closes it, so a few idle connections stop every scrape
// (measured in docs/OPERATIONS.md). libmicrohttpd waits on every connection in one epoll
// thread, so idle or slow clients cost a file descriptor each, not the endpoint: each is closed
// after `idle_timeout_seconds` without traffic. When a new connection takes the last of
// `max_connections` slots, the oldest open connection is shut down (a scrape is answered in
// milliseconds, so the oldest is an idle or stalled client): the endpoint keeps accepting, and a
// scrape never waits in the listen backlog for an idle timeout (docs/OPERATIONS.md).
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

struct MHD_Daemon;
struct MHD_Connection;

namespace prometheus {
class Collectable;
}

namespace motion::server {

struct MetricsLimits {
  unsigned max_connections = 256;
  unsigned idle_timeout_seconds = 10;  // a scrape takes milliseconds; Prometheus reconnects
};

class MetricsEndpoint {
 public:
  // `address` is HOST:PORT (IPv4 host, "localhost" or empty for all interfaces; port 0 = any).
  // Throws InvalidArgument when it cannot listen. A scrape serves what `collectables` hold, in
  // that order.
  MetricsEndpoint(const std::string& address,
                  std::vector<std::shared_ptr<const prometheus::Collectable>> collectables,
                  MetricsLimits limits = {});
  ~MetricsEndpoint();
  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;
  int port() const { return port_; }
  unsigned open_connections() const;
  unsigned evicted_connections() const;  // shut down to make room, since the start

  // The open connections and their sockets, oldest first (MHD's connection notifications keep it).
  struct Connections {
    unsigned cap = 0;
    mutable std::mutex mu;
    std::list<std::pair<MHD_Connection*, int>> open;
    unsigned evicted = 0;
  };

 private:
  std::vector<std::shared_ptr<const prometheus::Collectable>> collectables_;
  Connections connections_;
  MHD_Daemon* daemon_ = nullptr;
  int port_ = 0;
};

}  // namespace motion::server
