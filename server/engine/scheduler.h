#pragma once
// The step scheduler: step loops, each a thread that gathers every one of its sessions due for a
// frame into one batched generator step per tick (per model version), so N sessions cost one
// forward pass, not N; a server runs one loop per core it gives to inference.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "model/generate/generator.h"
#include "model/generate/output_space.h"
#include "server/engine/registry.h"

namespace motion::server {

class Metrics;
using Clock = std::chrono::steady_clock;

// One frame for a sink. `values` is the scheduler's own buffer, reused every tick: valid only
// during on_frame (a sink copies what it keeps), so handing a frame on allocates nothing.
struct GeneratedFrame {
  int64_t index = 0;
  const std::vector<float>& values;
  Clock::time_point due;  // paced: when the frame was due; unpaced: when the session was ready
  bool paced = false;
  // In-place sessions (OutputSpace): the root's motion since the frame before; else null.
  const RootMotion* root_motion = nullptr;
  // The first frame made with a control command: when the command arrived (else the epoch), so
  // its sink can report the command's latency to the frame the client gets.
  Clock::time_point commanded{};
};

// Where a session's frames go (a Stream call, a Generate call). Called on the scheduler thread
// without scheduler locks held; implementations must not block.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void on_frame(const GeneratedFrame& frame) = 0;
  // After the last frame (max_frames reached; error = false) or when the generator failed.
  virtual void on_end(bool error, const std::string& message) = 0;
};

struct SessionOptions {
  double fps = 0;               // > 0: paced, a frame due every 1/fps s; 0: unpaced
  int64_t max_frames = 0;       // 0 = unbounded
  bool flow_controlled = true;  // unpaced: next frame only after writable(); false: always due
  // Sessions with the same non-null tag (a StreamGroup call) are placed together,
  // kGroupPlacement at a time on one loop and phase, so a tick's frames of a small group come
  // from one step and a large group still spreads over loops and phases.
  const void* group = nullptr;
  // Steerable models: controls applied at the frames they name (Generate's joystick script).
  std::vector<std::pair<int64_t, ControlRequest>> controls;
};

// The scheduler's record of one session. All mutable fields belong to its step loop: they are
// changed only under the loop's lock, and `state` only on its thread.
class Session {
 public:
  // `output` (optional) rewrites each frame into the client's output space.
  Session(std::shared_ptr<LoadedModel> model, SessionState state, SessionOptions options,
          std::weak_ptr<FrameSink> sink, std::unique_ptr<OutputTransform> output = nullptr);
  const std::shared_ptr<LoadedModel>& model() const { return model_; }
  const SessionOptions& options() const { return options_; }
  // The frame rewriting, if any; its skeleton and space are fixed, so any thread may read them.
  const OutputTransform* output() const { return output_.get(); }

 private:
  friend class StepLoop;
  friend class Scheduler;
  const std::shared_ptr<LoadedModel> model_;
  const SessionOptions options_;
  const std::weak_ptr<FrameSink> sink_;
  SessionState state_;
  std::unique_ptr<OutputTransform> output_;  // on the step loop's thread, like state_
  // Scheduling, under its StepLoop's mu_:
  bool paused_ = false;
  bool ended_ = false;
  bool writable_ = true;        // unpaced: previous frame written
  bool show_current_ = true;    // next frame is the current pose (start, reseed), not a step
  Clock::time_point due_;       // paced: next due; unpaced: ready since
  int slot_ = 0;                // paced: which of the period's kPacedSlots phases it is due at
  int64_t next_index_ = 0;
  std::optional<SessionState> pending_state_;  // reseed, applied on the scheduler thread
  bool pending_keep_rng_ = false;
  std::optional<float> pending_noise_;
  // Control commands not applied yet, in order of the frame they apply at (kNextFrame: the next).
  struct PendingControl {
    int64_t frame;
    ControlRequest request;
    Clock::time_point received;
  };
  std::vector<PendingControl> controls_;
  bool steered_ = false;  // a control was applied: a reseed keeps the session's target
  size_t loop_ = 0;             // its step loop, set once by Scheduler::add before it is shared
};

// One thread and its sessions (the methods as Scheduler's below).
class StepLoop {
 public:
  StepLoop(int max_batch, double max_queue_delay_ms, Metrics* metrics,
           std::function<void()> after_frames);
  ~StepLoop();
  StepLoop(const StepLoop&) = delete;
  StepLoop& operator=(const StepLoop&) = delete;

  // Adds all under one lock, so they fall due together (a Generate's sequences); paced ones on
  // phase `slot`, or round robin when it is -1.
  void add(const std::vector<std::shared_ptr<Session>>& sessions, int slot = -1);
  // The phase the next round-robin session would get, taken.
  int take_slot();
  void remove(const Session* session);
  void writable(const Session* session);
  void pause(const Session* session);
  void resume(const Session* session);
  void reseed(const Session* session, SessionState state, bool keep_rng);
  void set_noise(const Session* session, float noise_scale);
  void set_control(const Session* session, const ControlRequest& request, int64_t at_frame);
  size_t size() const;
  void stop();

 private:
  struct Entry {
    std::shared_ptr<Session> session;
    int64_t index;
    Clock::time_point due;
    bool show_current;
    bool last;
    Clock::time_point commanded;  // GeneratedFrame::commanded
  };
  void run();
  int take_slot_locked();
  // Picks batch_ under the lock; leaves it empty with `wake` set when nothing should run yet.
  void select_locked(Clock::time_point now, Clock::time_point& wake);
  void execute();
  // Rewrites the batch's frames of sessions with an output space (OutputTransform).
  void transform_outputs();

  const size_t max_batch_;
  const Clock::duration max_delay_;
  Metrics* metrics_;
  const std::function<void()> after_frames_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::unordered_map<const Session*, std::shared_ptr<Session>> sessions_;
  int next_slot_ = 0;           // the phase the next paced session gets (round robin)
  // Unpaced sessions waiting for their write and those due, counted by each select and kept up
  // to date by writable() in between, which wakes the loop only when they change its decision.
  size_t awaiting_writes_ = 0, ready_unpaced_ = 0;
  // The scheduler thread's working set, kept between ticks so that a tick allocates nothing
  // once they have grown to the largest batch (the frames' values included).
  std::vector<Session*> ready_;
  std::vector<Entry> batch_;
  std::vector<std::vector<float>> values_;     // by batch position: the frame handed on
  std::vector<std::string> errors_;            // by batch position: empty = no error
  std::vector<RootMotion> root_motion_;        // by batch position: in-place sessions' motion
  std::vector<size_t> stepping_;               // batch positions that step, grouped by model
  std::vector<SessionState*> states_;          // one model's states in one step
  std::vector<std::vector<float>> step_out_;   // that step's outputs, swapped into values_
  std::thread thread_;
};

// Sessions spread over `threads` step loops: a new session (a Generate's sequences together) goes
// to the loop with the fewest and stays there, so frames of one session keep their order and the
// loops run their steps on separate cores. Each loop batches only its own sessions: more loops
// than cores would split batches for nothing.
class Scheduler {
 public:
  // after_frames (optional) runs on a loop's thread once it has handed a step's frames on: the
  // transport sends what their sinks wrote (server/transport/tcp_cork.h).
  Scheduler(int threads, int max_batch, double max_queue_delay_ms, Metrics* metrics,
            std::function<void()> after_frames = {});

  void add(const std::shared_ptr<Session>& session);
  void add(const std::vector<std::shared_ptr<Session>>& sessions);
  // The group (SessionOptions::group) has ended: its placement is forgotten.
  void forget_group(const void* group);
  // No frames are produced for the session after the batch in progress (if any).
  void remove(const Session* session) { loop(session).remove(session); }
  // Flow control: the session's previous frame has been written; it is due again.
  void writable(const Session* session) { loop(session).writable(session); }
  void pause(const Session* session) { loop(session).pause(session); }
  void resume(const Session* session) { loop(session).resume(session); }
  // Restart from `state` (a new Generator::start result); keep_rng keeps the noise sequence.
  void reseed(const Session* session, SessionState state, bool keep_rng) {
    loop(session).reseed(session, std::move(state), keep_rng);
  }
  void set_noise(const Session* session, float noise_scale) { loop(session).set_noise(session, noise_scale); }
  // A checked control (steering.h) from the frame `at_frame` on (kNextFrame: the next frame
  // made); frames already made are not redone.
  static constexpr int64_t kNextFrame = -1;
  void set_control(const Session* session, const ControlRequest& request, int64_t at_frame = kNextFrame) {
    loop(session).set_control(session, request, at_frame);
  }
  size_t size() const;
  size_t threads() const { return loops_.size(); }
  void stop();

 private:
  // Where a group's sessions go until kGroupPlacement are there.
  struct Placement {
    size_t loop = 0;
    int slot = 0;
    int sessions = 0;
  };
  StepLoop& loop(const Session* session) { return *loops_[session->loop_]; }
  size_t least_loaded() const;
  std::vector<std::unique_ptr<StepLoop>> loops_;
  std::mutex add_mu_;  // one add at a time picks the least loaded loop
  std::unordered_map<const void*, Placement> groups_;  // under add_mu_
};

}  // namespace motion::server
