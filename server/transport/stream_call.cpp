#include "server/transport/stream_call.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "model/data/error.h"
#include "server/transport/convert.h"
#include "server/transport/requests.h"
#include "server/transport/rpc_metrics.h"
#include "server/transport/status.h"
#include "server/transport/tcp_cork.h"

namespace motion::server {
namespace {

void set_timestamp(google::protobuf::Timestamp* t, std::chrono::system_clock::time_point when) {
  const auto ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(when.time_since_epoch()).count();
  t->set_seconds(ns / 1000000000);
  t->set_nanos(static_cast<int32_t>(ns % 1000000000));
}

std::chrono::system_clock::time_point to_wall(Clock::time_point t) {
  return std::chrono::system_clock::now() +
         std::chrono::duration_cast<std::chrono::system_clock::duration>(t - Clock::now());
}

const char* command_name(v1::StreamRequest::CommandCase c) {
  switch (c) {
    case v1::StreamRequest::kOpen: return "open";
    case v1::StreamRequest::kPause: return "pause";
    case v1::StreamRequest::kResume: return "resume";
    case v1::StreamRequest::kReseed: return "reseed";
    case v1::StreamRequest::kSetNoiseScale: return "set_noise_scale";
    case v1::StreamRequest::kStop: return "stop";
    default: return "an empty or unknown command";
  }
}

const char* format_name(OutputFormat f) {
  switch (f) {
    case OutputFormat::kPositions: return "positions";
    case OutputFormat::kFeatures: return "features";
    default: return "channels";
  }
}

ResourceExhausted session_cap_reached(int max_sessions) {
  return ResourceExhausted("the server's session cap (" + std::to_string(max_sessions) +
                           ") is reached");
}

}  // namespace

StreamCall* StreamCall::create(Runtime& rt, grpc::CallbackServerContext* ctx) {
  auto call = std::make_shared<StreamCall>(rt, ctx);
  call->self_ = call;
  if (grpc::Status denied = rt.streaming.check(*ctx); !denied.ok())
    call->finish(denied, "unauthenticated");
  else if (!rt.accepting.load())
    call->finish({grpc::StatusCode::UNAVAILABLE, "server is not serving (starting or shutting down)"},
                 "unavailable");
  else
    call->read_next();
  return call.get();
}

StreamCall::StreamCall(Runtime& rt, grpc::CallbackServerContext* ctx)
    : rt_(rt), ctx_(ctx), peer_(ctx->peer()) {
  touch();
}

StreamCall::Stats StreamCall::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  Stats s;
  s.model_version = model_version_;
  s.frames_sent = frames_sent_;
  s.frames_dropped = frames_dropped_;
  s.paused = paused_;
  for (const auto& o : queue_) s.buffered_frames += o.frame ? 1 : 0;
  if (writing_ && current_.frame) ++s.buffered_frames;
  return s;
}

void StreamCall::read_next() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) return;
    ++starting_reads_;
  }
  StartRead(&request_);
  {
    std::lock_guard<std::mutex> lock(mu_);
    --starting_reads_;
  }
  pump();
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
    } else {
      command(request_);
    }
  } catch (...) {
    finish(current_exception_status(), "bad_request");
    return;
  }
  read_next();
}

// What open()'s steps hand on to each other.
struct StreamCall::Opening {
  OpenParams params;
  std::shared_ptr<LoadedModel> model;
  StyleMode style = StyleMode::kCurrent;
  uint64_t rng_seed = 0;
  std::string id;
  std::shared_ptr<Session> session;
};

void StreamCall::open(const v1::OpenSession& req) {
  Opening o;
  o.params = check_open(req, rt_.config);
  check_session_cap();
  o.model = resolve_model(rt_.registry, req.model_version(), "open.model_version");
  start_session(req, o);
  send_header(req, o);
  schedule(o);
}

// Before the model is loaded or a state made: a full server refuses cheaply.
void StreamCall::check_session_cap() const {
  if (rt_.sessions.size() >= static_cast<size_t>(rt_.config.max_sessions))
    throw session_cap_reached(rt_.config.max_sessions);
}

// The generator's start state, then the session under a fresh id in the manager and for the
// scheduler. The generator checks the seed and noise scale again; its errors get "open: ".
void StreamCall::start_session(const v1::OpenSession& req, Opening& o) {
  const ModelInfo& info = o.model->info();
  o.style = to_style(req.style(), info, "open.style");
  const Seed seed = to_seed(req.seed(), info, "open.seed");
  o.rng_seed = req.rng_seed() != 0 ? req.rng_seed() : random_rng_seed();
  SessionState state = with_field("open", [&] {
    return o.model->generator->start(seed, o.rng_seed, o.params.noise_scale, o.style, o.params.format);
  });
  socket_ = connection_socket(peer_);
  o.id = rt_.sessions.next_id();
  if (!rt_.sessions.add(o.id, shared_from_this())) throw session_cap_reached(rt_.config.max_sessions);
  SessionOptions options;
  options.fps = o.params.fps;
  options.max_frames = o.params.max_frames;
  o.session = std::make_shared<Session>(o.model, std::move(state), options, weak_from_this());
}

// The call's state and its header, queued as the first message, in one step: from here on
// the session is running.
void StreamCall::send_header(const v1::OpenSession& req, const Opening& o) {
  const ModelInfo& info = o.model->info();
  StreamItem header;
  auto* h = header.message.mutable_header();
  h->set_session_id(o.id);
  h->set_model_version(o.model->version);
  fill_skeleton(info, h->mutable_skeleton());
  h->set_format(to_proto(o.params.format));
  for (const auto& n : value_names(info, o.params.format)) h->add_value_names(n);
  h->set_fps(req.fps());
  h->set_model_fps(info.fps);
  h->set_rng_seed(o.rng_seed);
  h->set_style(to_proto(o.style));
  h->set_max_frames(o.params.max_frames);
  h->set_noise_scale(o.params.noise_scale);
  std::lock_guard<std::mutex> lock(mu_);
  id_ = o.id;
  session_ = o.session;
  model_version_ = o.model->version;
  style_ = o.style;
  format_ = o.params.format;
  registered_ = true;
  phase_ = Phase::kRunning;
  queue_.push_back(std::move(header));
}

// Counted, logged, and handed to the scheduler, which produces the frames from here on.
void StreamCall::schedule(const Opening& o) {
  o.model->sessions.fetch_add(1);
  rt_.metrics.session_started();
  rt_.metrics.sessions_active.Increment();
  spdlog::info("session {} start peer={} model={} fps={} format={} max_frames={} rng_seed={}", o.id,
               peer_, o.model->version, o.params.fps, format_name(o.params.format),
               o.params.max_frames, o.rng_seed);
  rt_.scheduler.add(o.session);
  pump();
}

void StreamCall::command(const v1::StreamRequest& req) {
  const auto kind = req.command_case();
  if (kind == v1::StreamRequest::COMMAND_NOT_SET)
    throw InvalidArgument("command: the message holds no known command");
  if (kind == v1::StreamRequest::kOpen)
    throw InvalidArgument("open: the session is already open (open is only valid first)");
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (phase_ == Phase::kEnded)
      throw FailedPrecondition("session " + id_ + " has ended (" + end_reason_ + "); cannot " +
                               command_name(kind));
  }
  Scheduler& s = rt_.scheduler;
  const Session* key = session_.get();
  switch (kind) {
    case v1::StreamRequest::kPause:
    case v1::StreamRequest::kResume: {
      const bool pause = kind == v1::StreamRequest::kPause;
      pause ? s.pause(key) : s.resume(key);
      std::lock_guard<std::mutex> lock(mu_);
      paused_ = pause;
      break;
    }
    case v1::StreamRequest::kSetNoiseScale: {
      const float noise =
          to_noise_scale(true, req.set_noise_scale().noise_scale(), "set_noise_scale.noise_scale");
      s.set_noise(key, noise);
      break;
    }
    case v1::StreamRequest::kReseed: {
      const auto& model = session_->model();
      const ModelInfo& info = model->info();
      const Seed seed = to_seed(req.reseed().seed(), info, "reseed.seed");
      const uint64_t rng = req.reseed().rng_seed();
      // Style, format and the current noise scale carry over; the scheduler keeps the rng
      // stream when rng_seed is 0.
      SessionState state = with_field("reseed", [&] {
        return model->generator->start(seed, rng != 0 ? rng : 1, 1.0f, style_, format_);
      });
      s.reseed(key, std::move(state), rng == 0);
      break;
    }
    case v1::StreamRequest::kStop: {
      {
        std::lock_guard<std::mutex> lock(mu_);
        end_locked(v1::END_REASON_STOPPED, "stopped by the client");
      }
      close_session("stopped");
      pump();
      break;
    }
    default: break;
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
    auto* f = out.message.mutable_frame();
    f->set_index(frame.index);
    const double fps = session_->model()->info().fps;
    f->set_time_seconds(fps > 0 ? static_cast<double>(frame.index) / fps : 0);
    if (frame.paced)
      set_timestamp(f->mutable_due_time(), to_wall(frame.due));
    else
      f->clear_due_time();
    f->mutable_values()->Assign(frame.values.begin(), frame.values.end());
    // sent_time and dropped_frames: before_write_locked.
    // A frame still waiting behind the one in flight is stale now: the newer one replaces it.
    for (auto& queued : queue_) {
      if (!queued.frame) continue;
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
  spdlog::warn("session {} idle for {:.1f} s: cancelling", id_,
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
  rt_.scheduler.remove(session_.get());
  rt_.sessions.remove(id_);
  session_->model()->sessions.fetch_sub(1);
  rt_.metrics.sessions_active.Decrement();
  rt_.metrics.session_ended(why);
  spdlog::info("session {} end reason={} frames_sent={} dropped={} model={}", id_, why, sent,
               dropped, model_version_);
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
  if (item.paced)
    rt_.metrics.frame_lateness_seconds.Observe(
        std::max(0.0, std::chrono::duration<double>(Clock::now() - item.due).count()));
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
  if (frame && session_->options().fps <= 0) rt_.scheduler.writable(session_.get());
  pump();
}

void StreamCall::OnCancel() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    queue_.clear();
  }
  finish({grpc::StatusCode::CANCELLED, "cancelled"}, "cancelled");
}

void StreamCall::OnDone() {
  close_session("cancelled");
  auto self = std::move(self_);  // may be the last reference: nothing may follow
}

}  // namespace motion::server
