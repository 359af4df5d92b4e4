// tcp_cork on real loopback TCP connections: a call's peer leads to the server's socket, and a
// step's frames to one connection from the second on wait in the kernel until the step ends.
#include "server/transport/tcp_cork.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

namespace motion::server {
namespace {

// Both ends of a loopback TCP connection: `server` accepted, `client` connected.
struct Connection {
  int server = -1, client = -1;
  Connection() {
    const int listener = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t length = sizeof a;
    auto* address = reinterpret_cast<sockaddr*>(&a);
    if (bind(listener, address, sizeof a) != 0 || listen(listener, 1) != 0 ||
        getsockname(listener, address, &length) != 0)
      ADD_FAILURE() << "no loopback listener";
    client = socket(AF_INET, SOCK_STREAM, 0);
    if (connect(client, address, sizeof a) != 0) ADD_FAILURE() << "connect";
    server = accept(listener, nullptr, nullptr);
    close(listener);
  }
  ~Connection() {
    close(server);
    close(client);
  }
  // The client end as gRPC names the server's peer.
  std::string peer() const {
    sockaddr_in a{};
    socklen_t length = sizeof a;
    getsockname(client, reinterpret_cast<sockaddr*>(&a), &length);
    return "ipv4:127.0.0.1:" + std::to_string(ntohs(a.sin_port));
  }
};

bool corked(int fd) {
  int on = 0;
  socklen_t length = sizeof on;
  EXPECT_EQ(getsockopt(fd, IPPROTO_TCP, TCP_CORK, &on, &length), 0);
  return on != 0;
}

// What has arrived at `fd` within `wait_ms` (0: only what is there now).
std::string received(int fd, int wait_ms) {
  pollfd p{fd, POLLIN, 0};
  if (poll(&p, 1, wait_ms) != 1) return "";
  char buffer[64];
  const ssize_t n = recv(fd, buffer, sizeof buffer, MSG_DONTWAIT);
  return n > 0 ? std::string(buffer, static_cast<size_t>(n)) : "";
}

TEST(TcpCork, FindsTheServersSocketOfAConnectionByItsPeer) {
  const Connection c;
  EXPECT_EQ(connection_socket(c.peer()), c.server);
  EXPECT_EQ(connection_socket(c.peer()), c.server);  // found again without a scan
  EXPECT_EQ(connection_socket("unix:/tmp/motion.sock"), -1);
  EXPECT_EQ(connection_socket("ipv4:127.0.0.1:1"), -1);
  // A connection opened later is found by the next scan (scans are at most ten a second).
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  const Connection later;
  EXPECT_EQ(connection_socket(later.peer()), later.server);
}

TEST(TcpCork, HoldsAConnectionFromItsSecondFrameOfAStepUntilTheStepEnds) {
  const Connection a, b;
  hold_for_step(a.server);
  EXPECT_FALSE(corked(a.server));
  ASSERT_EQ(send(a.server, "1", 1, 0), 1);
  EXPECT_EQ(received(a.client, 1000), "1");  // the first frame is not held
  hold_for_step(a.server);
  hold_for_step(b.server);
  hold_for_step(-1);  // a call without a TCP socket
  EXPECT_TRUE(corked(a.server));
  EXPECT_FALSE(corked(b.server));
  ASSERT_EQ(send(a.server, "2", 1, 0), 1);
  ASSERT_EQ(send(a.server, "3", 1, 0), 1);
  EXPECT_EQ(received(a.client, 0), "");  // waits in the kernel for the step's end
  release_step();
  EXPECT_FALSE(corked(a.server));
  std::string both = received(a.client, 1000);
  if (both.size() < 2) both += received(a.client, 1000);
  EXPECT_EQ(both, "23");
  // The next step counts afresh.
  hold_for_step(a.server);
  EXPECT_FALSE(corked(a.server));
  release_step();
}

}  // namespace
}  // namespace motion::server
