#pragma once
// What both bidirectional reactors (StreamCall, GroupCall) add to the write queue: their start
// (admitted or refused), one read at a time into `request_`, Finish held back while a StartRead
// is being started (gRPC may run OnReadDone inline, and Finish must not overtake it), and a
// cancelled call's end.
#include <grpcpp/grpcpp.h>

#include <mutex>
#include <string>

#include "server/transport/runtime.h"
#include "server/transport/write_queue.h"

namespace motion::server {

template <typename Request, typename Response, typename Item>
class BidiCall : public WriteQueue<grpc::ServerBidiReactor<Request, Response>, Item> {
 public:
  // A new `Call` that reads its first message, or finishes at once when admit() refuses it;
  // gRPC owns it until OnDone, so it holds itself until then.
  template <typename Call>
  static Call* start(Runtime& rt, grpc::CallbackServerContext* ctx) {
    auto call = std::make_shared<Call>(rt, ctx);
    BidiCall& base = *call;
    base.self_ = call;
    if (grpc::Status refused = admit(rt, *ctx); !refused.ok())
      base.finish(refused, "refused");
    else
      base.read_next();
    return call.get();
  }

 protected:
  // Starts the next read unless the call is finishing.
  void read_next() {
    {
      std::lock_guard<std::mutex> lock(this->mu_);
      if (this->finishing_) return;
      ++starting_reads_;
    }
    this->StartRead(&request_);
    {
      std::lock_guard<std::mutex> lock(this->mu_);
      --starting_reads_;
    }
    this->pump();
  }
  bool may_finish_locked() const override { return starting_reads_ == 0; }

  // Ends the call's sessions (logged and counted with `reason`), writes what is still queued,
  // then finishes with `status`; idempotent.
  virtual void finish(const grpc::Status& status, const std::string& reason) = 0;

  void OnCancel() override {
    {
      std::lock_guard<std::mutex> lock(this->mu_);
      this->queue_.clear();
    }
    finish({grpc::StatusCode::CANCELLED, "cancelled"}, "cancelled");
  }

  // Releases the call's hold on itself, last thing in OnDone: it may be the last reference.
  void release() { auto self = std::move(self_); }

  Request request_;  // the read in progress

 private:
  std::shared_ptr<void> self_;
  int starting_reads_ = 0;  // under mu_
};

}  // namespace motion::server
