#include "server/transport/stream_call.h"

#include <spdlog/spdlog.h>

#include "model/data/error.h"
#include "server/transport/rpc_metrics.h"
#include "server/transport/session_steps.h"
#include "server/transport/status.h"
#include "server/transport/tcp_cork.h"

namespace motion::server {

StreamCall::StreamCall(Runtime& rt, grpc::CallbackServerContext* ctx)
    : rt_(rt), ctx_(ctx), peer_(ctx->peer()) {
  touch();
}

StreamCall::Stats StreamCall::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  Stats s;
  if (s_.model) s.model_version = s_.model->version;
  s.frames_sent = frames_sent_;
  s.frames_dropped = frames_dropped_;
  s.paused = paused_;
  for (const auto& o : queue_) s.buffered_frames += o.frame ? 1 : 0;
  if (writing_ && current_.frame) ++s.buffered_frames;
  return s;
}

void StreamCall::OnReadDone(bool ok) {
  if (!ok) {  // the client half-closed (or the call is being cancelled)
    Phase phase;
    {
      std::lock_guard<std::mutex> lock(mu_);
      phase = phase_;
    }
    if (ctx_->IsCancelled())
      finish({grpc::StatusCode::CANCELLED, "cancelled"}, "cancelled");
    else if (phase == Phase::kOpening)
      finish({grpc::StatusCode::INVALID_ARGUMENT, "open: the stream closed before an open message"},
             "bad_request");
    else
      finish(grpc::Status::OK, "client_closed");
    return;
  }
  touch();
  try {
    Phase phase;
    {
      std::lock_guard<std::mutex> lock(mu_);
      phase = phase_;
    }
    if (phase == Phase::kOpening) {
      if (!request_.has_open())
        throw InvalidArgument(std::string("open: the first message must be open, got ") +
                              command_name(request_.command_case()));
      open(request_.open());
    } else if (request_.has_set_control()) {
      try {
        command(request_);
      } catch (const FailedPrecondition&) {
        throw;  // the session has ended: nothing runs on
      } catch (...) {
        refuse(current_exception_status());
      }
    } else {
      command(request_);
    }
  } catch (...) {
    finish(current_exception_status(), "bad_request");
    return;
  }
  read_next();
}

// From here on the session is running: its state, header (the first message) and the
// scheduler's part under one lock.
void StreamCall::open(const v1::OpenSession& req) {
  OpenedSession s = open_session(rt_, req, shared_from_this(), weak_from_this());
  socket_ = connection_socket(peer_);
  StreamItem header;
  fill_header(s, req.fps(), header.message.mutable_header());
  {
    std::lock_guard<std::mutex> lock(mu_);
    s_ = std::move(s);
    registered_ = true;
    phase_ = Phase::kRunning;
    queue_.push_back(std::move(header));
    start_frames(rt_, s_, peer_);  // under the lock: a concurrent end closes a scheduled session
  }
  pump();
}

void StreamCall::refuse(const grpc::Status& status) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) return;
    StreamItem out;
    auto* e = out.message.mutable_error();
    e->set_code(static_cast<int32_t>(status.error_code()));
    e->set_message(status.error_message());
    queue_.push_back(std::move(out));
  }
  pump();
}

void StreamCall::command(const v1::StreamRequest& req) {
  check_command(req);
  const auto kind = req.command_case();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (phase_ == Phase::kEnded)
      throw FailedPrecondition("session " + s_.id + " has ended (" + end_reason_ + "); cannot " +
                               command_name(kind));
  }
  if (kind == v1::StreamRequest::kStop) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      end_locked(v1::END_REASON_STOPPED, "stopped by the client");
    }
    close_session("stopped");
    pump();
    return;
  }
  steer(rt_, s_, req);
  if (kind == v1::StreamRequest::kPause || kind == v1::StreamRequest::kResume) {
    std::lock_guard<std::mutex> lock(mu_);
    paused_ = kind == v1::StreamRequest::kPause;
  }
}

void StreamCall::on_frame(const GeneratedFrame& frame) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (phase_ != Phase::kRunning || finishing_) return;
    StreamItem out = std::move(spare_);  // every field of its Frame is set below
    out.frame = true;
    out.paced = frame.paced;
    out.due = frame.due;
    out.commanded = frame.commanded;
    fill_frame(frame, s_.model->info().fps, out.message.mutable_frame());
    // sent_time and dropped_frames: before_write_locked.
    // A frame still waiting behind the one in flight is stale now: the newer one replaces it.
    for (auto& queued : queue_) {
      if (!queued.frame) continue;
      fold_root_motion(queued.message.frame().root_motion(), s_, out.message.mutable_frame());
      out.commanded = std::max(out.commanded, queued.commanded);  // the command's first frame sent
      std::swap(queued, out);
      spare_ = std::move(out);
      ++frames_dropped_;
      rt_.metrics.frames_dropped.Increment();
      return;
    }
    queue_.push_back(std::move(out));
  }
  hold_for_step(socket_);
  pump();
}

void StreamCall::on_end(bool error, const std::string& message) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (phase_ != Phase::kRunning) return;
    end_locked(error ? v1::END_REASON_ERROR : v1::END_REASON_MAX_FRAMES,
               error ? "generator failed: " + message : "reached max_frames");
  }
  if (error) {
    finish({grpc::StatusCode::INTERNAL, "generator failed: " + message}, "error");
  } else {
    close_session("max_frames");
    pump();
  }
}

void StreamCall::end_locked(v1::EndReason reason, const std::string& message) {
  phase_ = Phase::kEnded;
  StreamItem out;
  auto* e = out.message.mutable_end();
  e->set_reason(reason);
  int64_t frames = frames_sent_ + (writing_ && current_.frame ? 1 : 0);
  for (const auto& o : queue_) frames += o.frame ? 1 : 0;
  e->set_frames(frames);
  e->set_dropped_frames(frames_dropped_);
  e->set_message(message);
  queue_.push_back(std::move(out));
}

void StreamCall::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) return;
    if (phase_ == Phase::kRunning) end_locked(v1::END_REASON_SHUTDOWN, "server shutting down");
  }
  finish({grpc::StatusCode::UNAVAILABLE,
          "server shutting down; reconnect with the last pose as a pose seed to continue"},
         "shutdown");
}

void StreamCall::cancel_if_idle(Clock::time_point now, Clock::duration timeout) {
  if (now - Clock::time_point(Clock::duration(last_progress_.load())) < timeout) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) return;
    if (end_reason_.empty()) end_reason_ = "idle";
  }
  spdlog::warn("session {} idle for {:.1f} s: cancelling", s_.id,
               std::chrono::duration<double>(timeout).count());
  ctx_->TryCancel();
}

void StreamCall::close_session(const std::string& reason) {
  std::string why;
  int64_t sent = 0, dropped = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (session_closed_ || !registered_) return;
    session_closed_ = true;
    if (end_reason_.empty()) end_reason_ = reason;
    why = end_reason_;
    sent = frames_sent_;
    dropped = frames_dropped_;
  }
  end_session(rt_, s_, why, sent, dropped);
}

void StreamCall::finish(const grpc::Status& status, const std::string& reason) {
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    first = begin_finish_locked(status);
  }
  if (first) close_session(reason);
  pump();  // also when already finishing: a failed write may be what it was waiting for
}

// Each frame says when it was sent and how many frames were dropped before it; paced frames
// count their lateness.
void StreamCall::before_write_locked(StreamItem& item) {
  if (!item.frame) return;
  auto* f = item.message.mutable_frame();
  set_timestamp(f->mutable_sent_time(), std::chrono::system_clock::now());
  f->set_dropped_frames(frames_dropped_);
  if (item.paced) observe_lateness(rt_.metrics, item.due);
  observe_control_latency(rt_.metrics, item.commanded);
}

void StreamCall::on_finish(const grpc::Status& status) { count_rpc(rt_.metrics, kStreamMethod, status); }

void StreamCall::OnWriteDone(bool ok) {
  bool frame = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
    frame = current_.frame;
    if (ok && frame) ++frames_sent_;
    if (frame) std::swap(spare_, current_);
    if (!ok) queue_.clear();  // the transport is gone
  }
  if (!ok) {
    finish({grpc::StatusCode::CANCELLED, "the client went away"}, "cancelled");
    return;
  }
  touch();
  if (frame && s_.params.fps <= 0) rt_.scheduler.writable(s_.session.get());
  pump();
}

void StreamCall::OnDone() {
  close_session("cancelled");
  release();  // nothing may follow
}

}  // namespace motion::server
