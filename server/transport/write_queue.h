#pragma once
// The write side the MotionSynthesis reactors share (StreamCall, GroupCall, GenerateCall): one
// write in flight, the messages after it waiting in order, and Finish only once the last is
// written (or the queue was dropped because the transport is gone). Back-pressure is the
// reactors' part: what they queue while a slow reader holds up the write in flight.
#include <grpcpp/grpcpp.h>

#include <deque>
#include <mutex>

namespace motion::server {

// `Reactor`: the gRPC reactor base (grpc::ServerBidiReactor<Req, Resp>,
// grpc::ServerWriteReactor<Resp>); `Item`: what waits in the queue, its message in `message`.
template <typename Reactor, typename Item>
class WriteQueue : public Reactor {
 protected:
  // Starts the next write, or Finish with the final status once finishing and nothing is left.
  // Takes mu_: call it without.
  void pump() {
    std::unique_lock<std::mutex> lock(mu_);
    if (writing_ || finished_) return;
    if (!queue_.empty()) {
      current_ = std::move(queue_.front());
      queue_.pop_front();
      writing_ = true;
      before_write_locked(current_);
      lock.unlock();
      this->StartWrite(&current_.message);
      return;
    }
    if (!finishing_ && complete_locked()) begin_finish_locked(grpc::Status::OK);
    if (!finishing_ || !may_finish_locked()) return;
    finished_ = true;
    const grpc::Status status = final_status_;
    lock.unlock();
    on_finish(status);
    this->Finish(status);
  }

  // Sets the final status; true the first time, later calls change nothing. What is queued is
  // still written before it.
  bool begin_finish_locked(const grpc::Status& status) {
    if (finishing_) return false;
    finishing_ = true;
    final_status_ = status;
    return true;
  }

  // Called by pump() under mu_:
  // `item` is about to be written (a Stream stamps its frames' send time here).
  virtual void before_write_locked(Item& /*item*/) {}
  // Everything the call will write is queued: Finish(OK) once it is written.
  virtual bool complete_locked() const { return false; }
  // Nothing else still needs the call (a Stream: no StartRead under way), so Finish may run.
  virtual bool may_finish_locked() const { return true; }
  // Called by pump() without mu_, just before Finish(status): the call counts itself.
  virtual void on_finish(const grpc::Status& /*status*/) {}

  // Guards the queue and the reactor's own state; never held across StartRead, StartWrite or
  // Finish (gRPC may run callbacks inline).
  mutable std::mutex mu_;
  std::deque<Item> queue_;
  Item current_;              // the write in flight while writing_
  bool writing_ = false;
  bool finishing_ = false;    // the final status is set
  bool finished_ = false;     // Finish has been called
  grpc::Status final_status_;
};

}  // namespace motion::server
