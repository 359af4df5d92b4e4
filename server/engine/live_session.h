#pragma once
// A live streamed session as the session manager sees it: what the idle sweep, server shutdown
// and tests need. The transport's StreamCall and a StreamGroup's GroupMember implement it;
// naming them here instead would tie the session manager to gRPC.
#include <chrono>
#include <cstdint>
#include <string>

namespace motion::server {

class LiveSession {
 public:
  struct Stats {
    std::string model_version;
    int64_t frames_sent = 0;
    int64_t frames_dropped = 0;
    int buffered_frames = 0;  // frames produced but not yet handed to the transport
    bool paused = false;      // a pause has reached the scheduler (no resume since)
  };

  virtual ~LiveSession() = default;
  virtual Stats stats() const = 0;
  // Server shutdown: SessionEnd(SHUTDOWN), then UNAVAILABLE.
  virtual void shutdown() = 0;
  // Cancels the call when neither side made progress for `timeout`.
  virtual void cancel_if_idle(std::chrono::steady_clock::time_point now,
                              std::chrono::steady_clock::duration timeout) = 0;
};

}  // namespace motion::server
