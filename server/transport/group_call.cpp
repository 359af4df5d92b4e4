#include "server/transport/group_call.h"

#include <spdlog/spdlog.h>

#include "model/data/error.h"
#include "server/transport/rpc_metrics.h"
#include "server/transport/session_steps.h"
#include "server/transport/status.h"
#include "server/transport/tcp_cork.h"

namespace motion::server {

// One session of a group: what the scheduler and the session manager hold. Its fields belong to
// the group and change under the group's lock.
class GroupMember : public LiveSession,
                    public FrameSink,
                    public std::enable_shared_from_this<GroupMember> {
 public:
  GroupMember(std::weak_ptr<GroupCall> group, uint32_t key) : key(key), group_(std::move(group)) {}

  Stats stats() const override {
    auto g = group_.lock();
    return g ? g->stats(*this) : Stats{};
  }
  void shutdown() override {
    if (auto g = group_.lock()) g->shutdown();
  }
  void cancel_if_idle(Clock::time_point now, Clock::duration timeout) override {
    if (auto g = group_.lock()) g->cancel_if_idle(now, timeout);
  }
  void on_frame(const GeneratedFrame& frame) override {
    if (auto g = group_.lock()) g->on_frame(*this, frame);
  }
  void on_end(bool error, const std::string& message) override {
    if (auto g = group_.lock()) g->on_end(*this, error, message);
  }

  const uint32_t key;
  OpenedSession s;
  bool running = false;  // header queued, no SessionEnd yet
  bool closed = false;   // close_member has run
  bool paused = false;
  int64_t frames_sent = 0, frames_dropped = 0;
  int buffered = 0;                        // frames queued or in flight
  uint64_t pending_message = UINT64_MAX;   // the message holding its newest frame, if queued
  size_t pending_frame = 0;                // that frame's index in the message's frames

 private:
  const std::weak_ptr<GroupCall> group_;
};

namespace {

// Past this a new message starts: one read of many opens (each header holds the skeleton)
// becomes several messages, none near the client's receive limit.
constexpr size_t kMessageBytes = 1 << 20;
// A client whose unread messages pile up past this is not reading: the call ends.
constexpr size_t kMaxQueuedMessages = 64;

// This thread's groups with frames in the step being handed on; cleared after each step.
thread_local std::vector<std::shared_ptr<GroupCall>> step_groups;

}  // namespace

GroupCall::GroupCall(Runtime& rt, grpc::CallbackServerContext* ctx)
    : rt_(rt), ctx_(ctx), peer_(ctx->peer()), socket_(connection_socket(peer_)) {
  touch();
}

LiveSession::Stats GroupCall::stats(const GroupMember& m) const {
  std::lock_guard<std::mutex> lock(mu_);
  LiveSession::Stats s;
  if (m.s.model) s.model_version = m.s.model->version;
  s.frames_sent = m.frames_sent;
  s.frames_dropped = m.frames_dropped;
  s.buffered_frames = m.buffered;
  s.paused = m.paused;
  return s;
}

void GroupCall::OnReadDone(bool ok) {
  if (!ok) {  // the client half-closed (or the call is being cancelled)
    if (ctx_->IsCancelled())
      finish({grpc::StatusCode::CANCELLED, "cancelled"}, "cancelled");
    else
      finish(grpc::Status::OK, "client_closed");
    return;
  }
  touch();
  {
    std::unique_lock<std::mutex> lock(mu_);
    if (queue_.size() >= kMaxQueuedMessages) {
      const std::string why = std::to_string(queue_.size()) + " messages wait for the client to read";
      // Dropped: the call ends with its sessions, and the status waits behind the write in flight
      // anyway. Kept, they held ~64 MB for as long as the client stayed connected without reading
      // (docs/API.md, StreamGroup).
      queue_.clear();
      lock.unlock();
      finish({grpc::StatusCode::RESOURCE_EXHAUSTED, why}, "slow_reader");
      return;
    }
    if (request_.commands().empty()) {
      auto* e = add_event_locked(0, 64)->mutable_error();
      e->set_code(grpc::StatusCode::INVALID_ARGUMENT);
      e->set_message("commands: the request holds none");
    }
  }
  for (const v1::GroupCommand& c : request_.commands()) {
    try {
      command(c);
    } catch (...) {
      const grpc::Status status = current_exception_status();
      std::lock_guard<std::mutex> lock(mu_);
      auto* e = add_event_locked(c.key(), 64 + status.error_message().size())->mutable_error();
      e->set_code(static_cast<int32_t>(status.error_code()));
      e->set_message(status.error_message());
    }
  }
  read_next();
}

void GroupCall::command(const v1::GroupCommand& c) {
  const v1::StreamRequest& req = c.command();
  if (req.has_open()) return open(c.key(), req.open());
  check_command(req);
  std::shared_ptr<GroupMember> m;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) throw Unavailable("the group is ending");
    auto it = members_.find(c.key());
    if (it == members_.end())
      throw FailedPrecondition("key " + std::to_string(c.key()) +
                               " holds no running session (never opened, or ended); cannot " +
                               command_name(req.command_case()));
    m = it->second;
  }
  if (req.has_stop()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!m->running) return;  // it reached max_frames meanwhile: its SessionEnd is queued
      end_locked(*m, v1::END_REASON_STOPPED, "stopped by the client");
    }
    close_member(*m, "stopped");
    return;
  }
  steer(rt_, m->s, req);
  if (req.has_pause() || req.has_resume()) {
    std::lock_guard<std::mutex> lock(mu_);
    m->paused = req.has_pause();
  }
}

// The key is taken and the session scheduled under the lock, so a concurrent end of the group
// (shutdown, cancel) either sees the member or the member never starts.
void GroupCall::open(uint32_t key, const v1::OpenSession& req) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = members_.find(key); it != members_.end())
      throw InvalidArgument("open: key " + std::to_string(key) + " already holds session " +
                            it->second->s.id);
  }
  auto m = std::make_shared<GroupMember>(weak_from_this(), key);
  OpenedSession s = open_session(rt_, req, m, m, this);
  std::lock_guard<std::mutex> lock(mu_);
  if (finishing_ || members_.count(key) > 0) {  // ended, or the key taken meanwhile
    rt_.sessions.remove(s.id);
    if (finishing_) throw Unavailable("the group is ending");
    throw InvalidArgument("open: key " + std::to_string(key) + " is already taken");
  }
  m->s = std::move(s);
  m->running = true;
  members_.emplace(key, m);
  v1::GroupEvent* e = add_event_locked(key, 0);
  fill_header(m->s, req.fps(), e->mutable_header());
  queue_.back().bytes += e->ByteSizeLong();
  start_frames(rt_, m->s, peer_);
}

GroupItem& GroupCall::building_locked(size_t bytes) {
  if (queue_.empty() || queue_.back().bytes + bytes > kMessageBytes) {
    queue_.push_back(std::move(spare_));
    spare_ = GroupItem{};
    ++messages_queued_;
  }
  queue_.back().bytes += bytes;
  return queue_.back();
}

v1::GroupEvent* GroupCall::add_event_locked(uint32_t key, size_t bytes) {
  v1::GroupEvent* e = building_locked(bytes).message.add_events();
  e->set_key(key);
  return e;
}

void GroupCall::on_frame(GroupMember& m, const GeneratedFrame& frame) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!m.running || finishing_) return;
    const double fps = m.s.model->info().fps;
    const uint64_t first_queued = messages_queued_ - queue_.size();
    if (m.pending_message >= first_queued && m.pending_message < messages_queued_) {
      // Its previous frame still waits: the newer one replaces it.
      GroupItem& item = queue_[m.pending_message - first_queued];
      GroupItem::FrameRef& ref = item.frames[m.pending_frame];
      v1::Frame* waiting = item.message.mutable_events(ref.event)->mutable_frame();
      const v1::RootMotion older = waiting->root_motion();
      fill_frame(frame, fps, waiting);
      fold_root_motion(older, m.s, waiting);
      ref.paced = frame.paced;
      ref.due = frame.due;
      ref.commanded = std::max(ref.commanded, frame.commanded);
      ++m.frames_dropped;
      rt_.metrics.frames_dropped.Increment();
    } else {
      v1::GroupEvent* e = add_event_locked(m.key, frame.values.size() * sizeof(float) + 64);
      GroupItem& item = queue_.back();
      fill_frame(frame, fps, e->mutable_frame());
      m.pending_message = messages_queued_ - 1;
      m.pending_frame = item.frames.size();
      item.frames.push_back({m.shared_from_this(), item.message.events_size() - 1, frame.paced, frame.due,
                             frame.commanded});
      ++m.buffered;
    }
  }
  join_step();
}

void GroupCall::join_step() {
  for (const auto& g : step_groups)
    if (g.get() == this) return;
  step_groups.push_back(shared_from_this());
}

void GroupCall::on_end(GroupMember& m, bool error, const std::string& message) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!m.running) return;
    end_locked(m, error ? v1::END_REASON_ERROR : v1::END_REASON_MAX_FRAMES,
               error ? "generator failed: " + message : "reached max_frames");
  }
  close_member(m, error ? "error" : "max_frames");
  join_step();
}

void GroupCall::free_key_locked(GroupMember& m) {
  m.running = false;
  if (auto it = members_.find(m.key); it != members_.end() && it->second.get() == &m)
    members_.erase(it);
}

void GroupCall::end_locked(GroupMember& m, v1::EndReason reason, const std::string& message) {
  free_key_locked(m);
  auto* e = add_event_locked(m.key, 64 + message.size())->mutable_end();
  e->set_reason(reason);
  e->set_frames(m.frames_sent + m.buffered);
  e->set_dropped_frames(m.frames_dropped);
  e->set_message(message);
}

void GroupCall::close_member(GroupMember& m, const std::string& why) {
  int64_t sent = 0, dropped = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (m.closed) return;
    m.closed = true;
    sent = m.frames_sent;
    dropped = m.frames_dropped;
  }
  end_session(rt_, m.s, why, sent, dropped);
}

void GroupCall::end_all(const std::string& reason, bool queue_end) {
  std::vector<std::shared_ptr<GroupMember>> running;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [key, m] : members_) running.push_back(m);
    for (const auto& m : running) {
      if (queue_end)
        end_locked(*m, v1::END_REASON_SHUTDOWN, "server shutting down");
      else
        free_key_locked(*m);
    }
  }
  for (const auto& m : running) close_member(*m, reason);
}

void GroupCall::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) return;
  }
  end_all("shutdown", true);
  finish({grpc::StatusCode::UNAVAILABLE,
          "server shutting down; reconnect with the last poses as pose seeds to continue"},
         "shutdown");
}

void GroupCall::cancel_if_idle(Clock::time_point now, Clock::duration timeout) {
  if (now - Clock::time_point(Clock::duration(last_progress_.load())) < timeout) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_ || idle_cancelled_) return;  // the sweep asks once per session
    idle_cancelled_ = true;
  }
  spdlog::warn("group from {} idle for {:.1f} s: cancelling", peer_,
               std::chrono::duration<double>(timeout).count());
  ctx_->TryCancel();
}

void GroupCall::finish(const grpc::Status& status, const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    begin_finish_locked(status);
  }
  end_all(reason, false);
  pump();  // also when already finishing: a failed write may be what it was waiting for
}

void GroupCall::send_step() {
  hold_for_step(socket_);
  pump();
}

// Every frame of the message says when it was sent and how many of its session's frames were
// dropped before it; paced frames count their lateness.
void GroupCall::before_write_locked(GroupItem& item) {
  if (item.frames.empty()) return;
  google::protobuf::Timestamp sent;
  set_timestamp(&sent, std::chrono::system_clock::now());
  for (const GroupItem::FrameRef& ref : item.frames) {
    v1::Frame* f = item.message.mutable_events(ref.event)->mutable_frame();
    *f->mutable_sent_time() = sent;
    f->set_dropped_frames(ref.member->frames_dropped);
    if (ref.paced) observe_lateness(rt_.metrics, ref.due);
    observe_control_latency(rt_.metrics, ref.commanded);
  }
}

void GroupCall::on_finish(const grpc::Status& status) {
  count_rpc(rt_.metrics, kStreamGroupMethod, status);
}

void GroupCall::OnWriteDone(bool ok) {
  // Its own list: once writing_ is false another thread's pump may start the next write, whose
  // OnWriteDone can run while this one still hands its sessions on (a member list shared by the
  // two corrupted the heap: CI, StreamGroup.DisconnectFreesEverySessionAndTheCallIsCounted).
  std::vector<std::shared_ptr<Session>> written_unpaced;
  {
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
    for (const GroupItem::FrameRef& ref : current_.frames) {
      GroupMember& m = *ref.member;
      if (ok) ++m.frames_sent;
      --m.buffered;
      if (!ref.paced && m.running) written_unpaced.push_back(m.s.session);
    }
    spare_ = std::move(current_);
    spare_.message.Clear();  // keeps its events for the next message
    spare_.frames.clear();
    spare_.bytes = 0;
    if (!ok) queue_.clear();  // the transport is gone
  }
  if (!ok) {
    finish({grpc::StatusCode::CANCELLED, "the client went away"}, "cancelled");
    return;
  }
  touch();
  for (const auto& session : written_unpaced) rt_.scheduler.writable(session.get());
  pump();
}

void GroupCall::OnDone() {
  end_all("cancelled", false);
  rt_.scheduler.forget_group(this);
  release();  // nothing may follow
}

void send_group_steps() {
  for (const auto& group : step_groups) group->send_step();
  step_groups.clear();
}

}  // namespace motion::server
