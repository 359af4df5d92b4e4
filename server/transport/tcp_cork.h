#pragma once
// One TCP send per connection and step. A step loop hands a step's frames to their streams one
// after another, and gRPC's transport writes each inline: a sendmsg, a loopback or network packet
// and a wake-up of the reader per frame, even when all the streams share one connection.
// gRPC's C++ API cannot hold writes across streams (its buffer hint keeps a stream's message
// back until that stream writes again), so the kernel does: TCP_CORK on the connection from its
// second frame of the step until the step's last frame is handed on, then the frames leave in
// full segments. The first frame of each connection is not held; nothing waits longer than the
// hand-off of one step's frames (docs/PERFORMANCE.md, "One TCP send per connection and step").
#include <string>

namespace motion::server {

// The server's socket of the TCP connection whose other end is `peer`, as gRPC names it
// ("ipv4:127.0.0.1:5000", "ipv6:[::1]:5000"); -1 for other transports or when it is not found.
// Looks through the process's open sockets on a miss (at most ten times a second), so call it
// once per call, not per frame.
int connection_socket(const std::string& peer);

// On a step loop's thread, for each frame handed on: corks `fd` when this is its second frame
// of the step (fd < 0: nothing).
void hold_for_step(int fd);
// After the step's last frame: uncorks what hold_for_step corked on this thread.
void release_step();

}  // namespace motion::server
