#include "server/operations/metrics_http.h"

#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <prometheus/collectable.h>
#include <prometheus/metric_family.h>
#include <prometheus/text_serializer.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iterator>

#include "model/data/error.h"

namespace motion::server {
namespace {

// Binds and listens ourselves (rather than through MHD_OPTION_SOCK_ADDR) so that a bad address
// fails with the reason spelled out.
int listen_on(const std::string& address) {
  const auto colon = address.rfind(':');
  std::string host = colon == std::string::npos ? "" : address.substr(0, colon);
  const std::string port_text = colon == std::string::npos ? address : address.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_text.c_str(), &end, 10);
  if (port_text.empty() || *end != '\0' || port < 0 || port > 65535)
    throw InvalidArgument("metrics: '" + address + "' is not HOST:PORT");
  if (host == "localhost") host = "127.0.0.1";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (host.empty() || host == "0.0.0.0" || host == "*")
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
  else if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1)
    throw InvalidArgument("metrics: host '" + host + "' is not an IPv4 address");
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  const int one = 1;
  if (fd >= 0) setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(fd, 128) != 0) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) close(fd);
    throw InvalidArgument("metrics: cannot listen on '" + address + "': " + why);
  }
  return fd;
}

MHD_Result reply(MHD_Connection* connection, unsigned code, const std::string& type,
                 const std::string& body) {
  MHD_Response* response = MHD_create_response_from_buffer(
      body.size(), const_cast<char*>(body.data()), MHD_RESPMEM_MUST_COPY);
  MHD_add_response_header(response, MHD_HTTP_HEADER_CONTENT_TYPE, type.c_str());
  const MHD_Result result = MHD_queue_response(connection, code, response);
  MHD_destroy_response(response);
  return result;
}

MHD_Result answer(void* cls, MHD_Connection* connection, const char* url, const char* method,
                  const char* /*version*/, const char* /*upload_data*/,
                  size_t* upload_data_size, void** /*state*/) {
  const auto& collectables =
      *static_cast<const std::vector<std::shared_ptr<const prometheus::Collectable>>*>(cls);
  if (*upload_data_size != 0) return MHD_NO;  // a body on GET: drop the connection
  if (std::strcmp(url, "/metrics") != 0)
    return reply(connection, MHD_HTTP_NOT_FOUND, "text/plain", "only GET /metrics is served here\n");
  if (std::strcmp(method, MHD_HTTP_METHOD_GET) != 0 && std::strcmp(method, MHD_HTTP_METHOD_HEAD) != 0)
    return reply(connection, MHD_HTTP_METHOD_NOT_ALLOWED, "text/plain", "only GET /metrics is served here\n");
  std::vector<prometheus::MetricFamily> families;
  for (const auto& c : collectables) {
    auto more = c->Collect();
    families.insert(families.end(), std::make_move_iterator(more.begin()),
                    std::make_move_iterator(more.end()));
  }
  return reply(connection, MHD_HTTP_OK, "text/plain; version=0.0.4; charset=utf-8",
               prometheus::TextSerializer().Serialize(families));
}

// Keeps MetricsEndpoint::Connections (at most max_connections entries, so a close's search is
// short). At the cap the oldest socket is shut down, not closed: MHD sees the end of the stream
// on it at once and closes and frees the connection itself.
void track(void* cls, MHD_Connection* connection, void** /*context*/, MHD_ConnectionNotificationCode code) {
  auto& c = *static_cast<MetricsEndpoint::Connections*>(cls);
  std::lock_guard<std::mutex> lock(c.mu);
  if (code == MHD_CONNECTION_NOTIFY_CLOSED) {
    c.open.remove_if([&](const auto& open) { return open.first == connection; });
    return;
  }
  const MHD_ConnectionInfo* info = MHD_get_connection_info(connection, MHD_CONNECTION_INFO_CONNECTION_FD);
  if (info == nullptr) return;
  if (c.open.size() + 1 >= c.cap && !c.open.empty()) {
    shutdown(c.open.front().second, SHUT_RDWR);
    ++c.evicted;
  }
  c.open.emplace_back(connection, info->connect_fd);
}

}  // namespace

MetricsEndpoint::MetricsEndpoint(
    const std::string& address,
    std::vector<std::shared_ptr<const prometheus::Collectable>> collectables, MetricsLimits limits)
    : collectables_(std::move(collectables)) {
  const int fd = listen_on(address);
  sockaddr_in addr{};
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  connections_.cap = limits.max_connections;
  daemon_ = MHD_start_daemon(
      MHD_USE_AUTO_INTERNAL_THREAD, 0, nullptr, nullptr, &answer, &collectables_,
      MHD_OPTION_LISTEN_SOCKET, fd, MHD_OPTION_CONNECTION_LIMIT, limits.max_connections,
      MHD_OPTION_CONNECTION_TIMEOUT, limits.idle_timeout_seconds, MHD_OPTION_NOTIFY_CONNECTION,
      &track, &connections_, MHD_OPTION_END);
  if (daemon_ == nullptr) {
    close(fd);
    throw InvalidArgument("metrics: cannot start the HTTP server on '" + address + "'");
  }
}

unsigned MetricsEndpoint::open_connections() const {
  return MHD_get_daemon_info(daemon_, MHD_DAEMON_INFO_CURRENT_CONNECTIONS)->num_connections;
}

unsigned MetricsEndpoint::evicted_connections() const {
  std::lock_guard<std::mutex> lock(connections_.mu);
  return connections_.evicted;
}

MetricsEndpoint::~MetricsEndpoint() { MHD_stop_daemon(daemon_); }  // also closes the socket

}  // namespace motion::server
