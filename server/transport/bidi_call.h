#pragma once
// What both bidirectional reactors (StreamCall, GroupCall) add to the write queue: one read at a
// time into `request_`, Finish held back while a StartRead is being started (gRPC may run
// OnReadDone inline, and Finish must not overtake it), and a cancelled call's end.
#include <grpcpp/grpcpp.h>

#include <mutex>
#include <string>

#include "server/transport/write_queue.h"

namespace motion::server {

template <typename Request, typename Response, typename Item>
class BidiCall : public WriteQueue<grpc::ServerBidiReactor<Request, Response>, Item> {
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

  Request request_;  // the read in progress

 private:
  int starting_reads_ = 0;  // under mu_
};

}  // namespace motion::server
