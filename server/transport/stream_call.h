#pragma once
// One MotionSynthesis.Stream call = one session: a gRPC callback reactor (no thread of its own)
// fed by the scheduler. At most one write is in flight and at most one frame waits behind it,
// so a reader that stops reading never makes the server buffer more than that.
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include "motion/v1/motion.grpc.pb.h"
#include "server/engine/live_session.h"
#include "server/engine/scheduler.h"
#include "server/transport/runtime.h"
#include "server/transport/session_steps.h"
#include "server/transport/bidi_call.h"

namespace motion::server {

// What waits in a Stream's write queue: the header, frames, the SessionEnd.
struct StreamItem {
  v1::StreamResponse message;
  bool frame = false;
  bool paced = false;
  Clock::time_point due;
  Clock::time_point commanded;  // GeneratedFrame::commanded
};

class StreamCall
    : public BidiCall<v1::StreamRequest, v1::StreamResponse, StreamItem>,
      public LiveSession,
      public FrameSink,
      public std::enable_shared_from_this<StreamCall> {
 public:
  // Made by BidiCall::start, which reads the open message first.
  StreamCall(Runtime& rt, grpc::CallbackServerContext* ctx);

  // LiveSession.
  Stats stats() const override;
  void shutdown() override;
  void cancel_if_idle(std::chrono::steady_clock::time_point now,
                      std::chrono::steady_clock::duration timeout) override;

  // FrameSink (scheduler thread).
  void on_frame(const GeneratedFrame& frame) override;
  void on_end(bool error, const std::string& message) override;

 private:
  enum class Phase { kOpening, kRunning, kEnded };

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnDone() override;

  // WriteQueue.
  void before_write_locked(StreamItem& item) override;
  void on_finish(const grpc::Status& status) override;

  void open(const v1::OpenSession& open);           // throws on a bad request
  void command(const v1::StreamRequest& request);  // throws on a bad request
  void refuse(const grpc::Status& status);          // a refused set_control: an error event
  // Ends the session (idempotent): frees it in the scheduler and the manager, logs, counts.
  void close_session(const std::string& reason);
  // Queues a SessionEnd and moves to kEnded.
  void end_locked(v1::EndReason reason, const std::string& message);
  void finish(const grpc::Status& status, const std::string& reason) override;  // BidiCall
  void touch() { last_progress_ = Clock::now().time_since_epoch().count(); }

  Runtime& rt_;
  grpc::CallbackServerContext* ctx_;
  std::string peer_;
  int socket_ = -1;  // the connection's, for tcp_cork.h; set by open before frames flow
  std::atomic<Clock::rep> last_progress_;

  // Under mu_ (WriteQueue's):
  Phase phase_ = Phase::kOpening;
  bool session_closed_ = false;
  bool registered_ = false;
  OpenedSession s_;  // set once by open, under mu_, before the scheduler has the session
  std::string end_reason_;
  int64_t frames_sent_ = 0;
  int64_t frames_dropped_ = 0;
  bool paused_ = false;
  // A written (or replaced) frame, kept so the next frame reuses its Frame message, timestamps
  // and values capacity instead of allocating them again.
  StreamItem spare_;
};

}  // namespace motion::server
