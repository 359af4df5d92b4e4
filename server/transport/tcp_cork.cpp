#include "server/transport/tcp_cork.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <chrono>
#include <cstdlib>
#include <mutex>
#include <unordered_map>
#include <utility>
#include <vector>

namespace motion::server {
namespace {

// The peer of a socket the way gRPC writes it (IPv4-mapped IPv6 as IPv4); empty if not TCP/IP.
std::string peer_of(int fd) {
  sockaddr_storage a{};
  socklen_t length = sizeof a;
  if (getpeername(fd, reinterpret_cast<sockaddr*>(&a), &length) != 0) return "";
  char host[INET6_ADDRSTRLEN] = {};
  if (a.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(a);
    inet_ntop(AF_INET, &v4.sin_addr, host, sizeof host);
    return "ipv4:" + std::string(host) + ":" + std::to_string(ntohs(v4.sin_port));
  }
  if (a.ss_family != AF_INET6) return "";
  const auto& v6 = reinterpret_cast<const sockaddr_in6&>(a);
  const std::string port = std::to_string(ntohs(v6.sin6_port));
  if (IN6_IS_ADDR_V4MAPPED(&v6.sin6_addr)) {
    inet_ntop(AF_INET, v6.sin6_addr.s6_addr + 12, host, sizeof host);
    return "ipv4:" + std::string(host) + ":" + port;
  }
  inet_ntop(AF_INET6, &v6.sin6_addr, host, sizeof host);
  return "ipv6:[" + std::string(host) + "]:" + port;
}

bool is_stream_socket(int fd) {
  int type = 0;
  socklen_t length = sizeof type;
  return getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &length) == 0 && type == SOCK_STREAM;
}

// peer -> socket of every TCP connection found by the last look through /proc/self/fd.
class ConnectionSockets {
 public:
  int find(const std::string& peer) {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = by_peer_.find(peer); it != by_peer_.end()) {
      if (peer_of(it->second) == peer) return it->second;
      by_peer_.erase(it);  // closed, its number reused
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - last_scan_ < std::chrono::milliseconds(100)) return -1;
    last_scan_ = now;
    scan();
    auto it = by_peer_.find(peer);
    return it == by_peer_.end() ? -1 : it->second;
  }

 private:
  void scan() {
    by_peer_.clear();
    DIR* dir = opendir("/proc/self/fd");
    if (!dir) return;
    const int own = dirfd(dir);
    while (const dirent* e = readdir(dir)) {
      char* end = nullptr;
      const int fd = static_cast<int>(std::strtol(e->d_name, &end, 10));
      if (*end != '\0' || end == e->d_name || fd == own || !is_stream_socket(fd)) continue;
      if (std::string peer = peer_of(fd); !peer.empty()) by_peer_[std::move(peer)] = fd;
    }
    closedir(dir);
  }

  std::mutex mu_;
  std::unordered_map<std::string, int> by_peer_;
  std::chrono::steady_clock::time_point last_scan_{};
};

void set_cork(int fd, int on) { setsockopt(fd, IPPROTO_TCP, TCP_CORK, &on, sizeof on); }

// This thread's connections of the step being handed on, with their frame counts; cleared, not
// freed, after each step.
thread_local std::vector<std::pair<int, int>> step_frames;

}  // namespace

int connection_socket(const std::string& peer) {
  if (peer.rfind("ipv4:", 0) != 0 && peer.rfind("ipv6:", 0) != 0) return -1;
  static ConnectionSockets sockets;
  return sockets.find(peer);
}

void hold_for_step(int fd) {
  if (fd < 0) return;
  for (auto& [held, frames] : step_frames)
    if (held == fd) {
      if (++frames == 2) set_cork(fd, 1);
      return;
    }
  step_frames.emplace_back(fd, 1);
}

void release_step() {
  for (const auto& [fd, frames] : step_frames)
    if (frames >= 2) set_cork(fd, 0);
  step_frames.clear();
}

}  // namespace motion::server
