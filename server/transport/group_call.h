#pragma once
// One MotionSynthesis.StreamGroup call: many sessions ("members", each named by the client's key)
// on one gRPC callback reactor. A step's frames for the group leave in one GroupResponse: each
// member's on_frame adds its frame to the message being built, and once the step loop has handed
// the whole step on, send_group_steps() (its after_frames hook) hands the message to gRPC. One
// write is in flight; behind it a member's newer frame replaces its older one, so a reader that
// stops reading makes the server hold at most two frames per member (one in the message in
// flight, one waiting) besides headers, ends and errors.
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "motion/v1/motion.grpc.pb.h"
#include "server/engine/scheduler.h"
#include "server/transport/runtime.h"
#include "server/transport/bidi_call.h"

namespace motion::server {

class GroupMember;

// What waits in a group's write queue: one message and, for each frame in it, its member (to
// stamp it when written, count it, and let an unpaced member step again).
struct GroupItem {
  struct FrameRef {
    std::shared_ptr<GroupMember> member;
    int event = 0;  // its index in message.events
    bool paced = false;
    Clock::time_point due;
    Clock::time_point commanded;  // GeneratedFrame::commanded
  };
  v1::GroupResponse message;
  std::vector<FrameRef> frames;
  size_t bytes = 0;  // about: to start a new message past kMessageBytes
};

class GroupCall : public BidiCall<v1::GroupRequest, v1::GroupResponse, GroupItem>,
      public std::enable_shared_from_this<GroupCall> {
 public:
  GroupCall(Runtime& rt, grpc::CallbackServerContext* ctx);

  // A member's scheduler and session-manager calls, forwarded.
  LiveSession::Stats stats(const GroupMember& member) const;
  void on_frame(GroupMember& member, const GeneratedFrame& frame);
  void on_end(GroupMember& member, bool error, const std::string& message);
  void shutdown();
  void cancel_if_idle(Clock::time_point now, Clock::duration timeout);
  // Hands the message built during a step to gRPC (step loop thread).
  void send_step();

 private:
  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnDone() override;

  // WriteQueue.
  void before_write_locked(GroupItem& item) override;
  void on_finish(const grpc::Status& status) override;

  void command(const v1::GroupCommand& command);  // throws on a bad one
  void open(uint32_t key, const v1::OpenSession& open);
  // The message being built (queue_'s last), a new one when there is none or it is full.
  GroupItem& building_locked(size_t bytes);
  v1::GroupEvent* add_event_locked(uint32_t key, size_t bytes);
  // The member stops running and its key is free (the caller holds a reference to it).
  void free_key_locked(GroupMember& member);
  // free_key_locked, and the member's SessionEnd queued.
  void end_locked(GroupMember& member, v1::EndReason reason, const std::string& message);
  // The scheduler and manager side of a member's end (once per member).
  void close_member(GroupMember& member, const std::string& why);
  // Ends every running member with `reason` (no SessionEnd unless queue_end) and closes them.
  void end_all(const std::string& reason, bool queue_end);
  void finish(const grpc::Status& status, const std::string& reason) override;  // BidiCall
  // On a step loop's thread: send_group_steps() sends what the step added.
  void join_step();
  void touch() { last_progress_ = Clock::now().time_since_epoch().count(); }

  Runtime& rt_;
  grpc::CallbackServerContext* ctx_;
  std::string peer_;
  int socket_ = -1;  // the connection's, for tcp_cork.h
  std::atomic<Clock::rep> last_progress_;

  // Under mu_ (WriteQueue's):
  std::unordered_map<uint32_t, std::shared_ptr<GroupMember>> members_;  // running, by key
  uint64_t messages_queued_ = 0;  // messages ever queued: queue_.back() is number this - 1
  bool idle_cancelled_ = false;
  GroupItem spare_;  // a written message, cleared, kept for its capacity
};

// The step loops' after_frames hook: sends each group's message of the step just handed on.
void send_group_steps();

}  // namespace motion::server
