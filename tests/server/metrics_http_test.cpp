// The /metrics endpoint over real sockets: idle and slow clients neither block a scrape nor stay
// forever, and the connection cap holds.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <prometheus/counter.h>
#include <prometheus/registry.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <vector>

#include "model/data/error.h"
#include "server/operations/metrics_http.h"

namespace motion::server {
namespace {

int connect_to(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  return fd;
}

// Reads until the peer closes or `seconds` pass (a hang guard); returns what arrived and whether
// the peer closed.
std::pair<std::string, bool> read_all(int fd, int seconds) {
  std::string out;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    char buf[4096];
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) return {out, true};
    out.append(buf, static_cast<size_t>(n));
  }
  return {out, false};
}

// The whole response; a failure if the server has not answered and closed within `seconds`.
std::string get(int port, const std::string& path, int seconds = 30) {
  const int fd = connect_to(port);
  const std::string req = "GET " + path + " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n";
  EXPECT_EQ(write(fd, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  auto [out, closed] = read_all(fd, seconds);
  EXPECT_TRUE(closed) << "no complete answer within " << seconds << " s: " << out;
  close(fd);
  return out;
}

// Below the default idle timeout (MetricsLimits), so a scrape that waits for idle connections to
// time out fails; an answer takes milliseconds (docs/OPERATIONS.md).
constexpr int kScrapeGuardSeconds = 5;

struct Fixture {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  Fixture() {
    prometheus::BuildCounter().Name("test_frames_total").Help("frames").Register(*registry).Add({}).Increment(3);
  }
};

TEST(MetricsHttp, ServesMetricsAnd404) {
  Fixture f;
  MetricsEndpoint endpoint("127.0.0.1:0", {f.registry});
  const std::string ok = get(endpoint.port(), "/metrics");
  EXPECT_NE(ok.find("HTTP/1.1 200"), std::string::npos) << ok;
  EXPECT_NE(ok.find("text/plain; version=0.0.4"), std::string::npos) << ok;
  EXPECT_NE(ok.find("test_frames_total 3"), std::string::npos) << ok;
  EXPECT_NE(get(endpoint.port(), "/").find("HTTP/1.1 404"), std::string::npos);
}

TEST(MetricsHttp, FiftyIdleConnectionsDoNotDelayAScrape) {
  Fixture f;
  MetricsEndpoint endpoint("127.0.0.1:0", {f.registry});
  std::vector<int> idle;
  for (int i = 0; i < 50; ++i) idle.push_back(connect_to(endpoint.port()));
  // Half of them have sent an incomplete request and stalled.
  for (size_t i = 0; i < idle.size(); i += 2) ASSERT_EQ(write(idle[i], "GET /met", 8), 8);
  const std::string ok = get(endpoint.port(), "/metrics", kScrapeGuardSeconds);
  EXPECT_NE(ok.find("HTTP/1.1 200"), std::string::npos) << ok;
  EXPECT_NE(ok.find("test_frames_total 3"), std::string::npos) << ok;
  for (int fd : idle) close(fd);
}

TEST(MetricsHttp, IdleClientIsDisconnectedAfterTheTimeout) {
  Fixture f;
  MetricsEndpoint endpoint("127.0.0.1:0", {f.registry}, {16, 1});
  const int stalled = connect_to(endpoint.port());
  ASSERT_EQ(write(stalled, "GET /met", 8), 8);
  EXPECT_TRUE(read_all(stalled, 30).second);  // closed by the server, not by our deadline
  close(stalled);
}

TEST(MetricsHttp, TheCapHoldsAndIdleConnectionsMakeWay) {
  Fixture f;
  MetricsEndpoint endpoint("127.0.0.1:0", {f.registry}, {4, 1});
  std::vector<int> idle;
  for (int i = 0; i < 6; ++i) idle.push_back(connect_to(endpoint.port()));
  const int scrape = connect_to(endpoint.port());
  const std::string req = "GET /metrics HTTP/1.0\r\n\r\n";
  ASSERT_EQ(write(scrape, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  // Never more than the cap open at once; the idle ones time out and the scrape is answered.
  std::string answer;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (answer.find("test_frames_total 3") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    EXPECT_LE(endpoint.open_connections(), 4u);
    pollfd p{scrape, POLLIN, 0};
    if (poll(&p, 1, 10) <= 0) continue;
    char buf[4096];
    const ssize_t n = read(scrape, buf, sizeof buf);
    if (n <= 0) break;
    answer.append(buf, static_cast<size_t>(n));
  }
  EXPECT_NE(answer.find("test_frames_total 3"), std::string::npos) << answer;
  close(scrape);
  for (int fd : idle) close(fd);
}

// More idle (and stalled) clients than the default cap, at the default limits: the oldest makes
// way for each new connection, so a scrape is answered at once instead of waiting in the listen
// backlog for an idle timeout (which would outlast the guard).
TEST(MetricsHttp, MoreIdleConnectionsThanTheCapDoNotDelayAScrape) {
  Fixture f;
  const MetricsLimits limits;
  MetricsEndpoint endpoint("127.0.0.1:0", {f.registry}, limits);
  ASSERT_LT(kScrapeGuardSeconds, static_cast<int>(limits.idle_timeout_seconds));
  const unsigned held = limits.max_connections + 44;
  std::vector<int> idle;
  for (unsigned i = 0; i < held; ++i) {
    idle.push_back(connect_to(endpoint.port()));
    if (i % 2) {
      ASSERT_EQ(write(idle.back(), "GET /met", 8), 8);
    }
  }
  const std::string ok = get(endpoint.port(), "/metrics", kScrapeGuardSeconds);
  EXPECT_NE(ok.find("HTTP/1.1 200"), std::string::npos) << ok;
  EXPECT_NE(ok.find("test_frames_total 3"), std::string::npos) << ok;
  EXPECT_LE(endpoint.open_connections(), limits.max_connections);
  EXPECT_GE(endpoint.evicted_connections(), held + 1 - limits.max_connections);
  for (int fd : idle) close(fd);
}

TEST(MetricsHttp, BadAddressesNameTheProblem) {
  Fixture f;
  try {
    MetricsEndpoint("127.0.0.1:http", {f.registry});
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("is not HOST:PORT"), std::string::npos);
  }
  MetricsEndpoint taken("127.0.0.1:0", {f.registry});
  try {
    MetricsEndpoint("127.0.0.1:" + std::to_string(taken.port()), {f.registry});
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("Address already in use"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace motion::server
