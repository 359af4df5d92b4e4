#include "server/engine/scheduler.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

#include "server/operations/metrics.h"

namespace motion::server {
namespace {

Clock::duration period_of(double fps) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps));
}

// Paced sessions of the same fps are put on a shared grid of due times: kPacedSlots phases per
// period (multiples of period / kPacedSlots since the clock's epoch), a session on one of them
// (round robin), so the sessions of a phase fall due together and share one batched step. One
// phase for all (the first version) made every frame of a tick wait for the whole tick's step:
// p99 lateness passed 15 ms at 68 sessions while a core was still two-thirds idle
// (docs/PERFORMANCE.md, "How the server is built for these numbers"). Costs a new session at
// most one period of start delay.
constexpr int kPacedSlots = 8;
// A group's sessions per loop and phase: a group of up to 16 gets its tick's frames from one
// step, and 1,000 in one group still fill the two loops' eight phases evenly (docs/PERFORMANCE.md,
// "StreamGroup").
constexpr int kGroupPlacement = 16;

Clock::time_point next_on_grid(Clock::time_point now, double fps, int slot) {
  const auto period = period_of(fps);
  const auto offset = period * slot / kPacedSlots;
  const auto since = now.time_since_epoch() - offset;
  return Clock::time_point((since + period - Clock::duration(1)) / period * period + offset);
}

}  // namespace

Session::Session(std::shared_ptr<LoadedModel> model, SessionState state, SessionOptions options,
                 std::weak_ptr<FrameSink> sink, std::unique_ptr<OutputTransform> output)
    : model_(std::move(model)), options_(options), sink_(std::move(sink)),
      state_(std::move(state)), output_(std::move(output)) {
  for (const auto& [frame, request] : options_.controls) controls_.push_back({frame, request, {}});
  std::stable_sort(controls_.begin(), controls_.end(), [](auto& a, auto& b) { return a.frame < b.frame; });
}

StepLoop::StepLoop(int max_batch, double max_queue_delay_ms, Metrics* metrics,
                   std::function<void()> after_frames)
    : max_batch_(static_cast<size_t>(std::max(1, max_batch))),
      max_delay_(std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double, std::milli>(max_queue_delay_ms))),
      metrics_(metrics),
      after_frames_(std::move(after_frames)),
      thread_([this] { run(); }) {}

StepLoop::~StepLoop() { stop(); }

void StepLoop::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

int StepLoop::take_slot_locked() {
  const int slot = next_slot_;
  next_slot_ = (next_slot_ + 1) % kPacedSlots;
  return slot;
}

int StepLoop::take_slot() {
  std::lock_guard<std::mutex> lock(mu_);
  return take_slot_locked();
}

void StepLoop::add(const std::vector<std::shared_ptr<Session>>& sessions, int slot) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    const auto now = Clock::now();
    for (const auto& s : sessions) {
      if (s->options_.fps > 0) {
        s->slot_ = slot >= 0 ? slot : take_slot_locked();
        s->due_ = next_on_grid(now, s->options_.fps, s->slot_);
      } else {
        s->due_ = now;
      }
      sessions_[s.get()] = s;
    }
  }
  cv_.notify_all();
}

void StepLoop::remove(const Session* s) {
  std::lock_guard<std::mutex> lock(mu_);
  sessions_.erase(s);
}

void StepLoop::writable(const Session* s) {
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = sessions_.find(s);
    if (it == sessions_.end() || it->second->writable_) return;
    it->second->writable_ = true;
    it->second->due_ = Clock::now();
    if (awaiting_writes_ > 0) --awaiting_writes_;
    ++ready_unpaced_;
    // Wake the loop only when this frame changes its decision: the first due session (the loop
    // may wait without a deadline), the last awaited write, or a full batch. Otherwise it sleeps
    // on to its queue-delay deadline; waking it for every write cost a futex round trip and a
    // scan of every session per frame.
    wake = ready_unpaced_ == 1 || awaiting_writes_ == 0 || ready_unpaced_ >= max_batch_;
  }
  if (wake) cv_.notify_all();
}

void StepLoop::pause(const Session* s) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(s);
  if (it != sessions_.end()) it->second->paused_ = true;
}

void StepLoop::resume(const Session* s) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = sessions_.find(s);
    if (it == sessions_.end() || !it->second->paused_) return;
    it->second->paused_ = false;
    // A paced timeline restarts now rather than bursting out the frames missed while paused.
    if (it->second->options_.fps > 0)
      it->second->due_ = next_on_grid(Clock::now(), it->second->options_.fps, it->second->slot_);
  }
  cv_.notify_all();
}

void StepLoop::reseed(const Session* s, SessionState state, bool keep_rng) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = sessions_.find(s);
    if (it == sessions_.end()) return;
    it->second->pending_state_ = std::move(state);
    it->second->pending_keep_rng_ = keep_rng;
  }
  cv_.notify_all();
}

void StepLoop::set_noise(const Session* s, float noise_scale) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(s);
  if (it != sessions_.end()) it->second->pending_noise_ = noise_scale;
}

void StepLoop::set_control(const Session* s, const ControlRequest& request, int64_t at_frame) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(s);
  if (it == sessions_.end()) return;
  auto& controls = it->second->controls_;
  // After every command due at or before its frame: commands for one frame apply in arrival order.
  const auto at = std::upper_bound(controls.begin(), controls.end(), at_frame,
                                   [](int64_t f, const Session::PendingControl& c) { return f < c.frame; });
  controls.insert(at, {at_frame, request, Clock::now()});
}

size_t StepLoop::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return sessions_.size();
}

void StepLoop::run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    Clock::time_point wake = Clock::time_point::max();
    select_locked(Clock::now(), wake);
    if (batch_.empty()) {
      if (wake == Clock::time_point::max())
        cv_.wait(lock);
      else
        cv_.wait_until(lock, wake);
      continue;
    }
    lock.unlock();
    execute();
    batch_.clear();  // drop session references outside the lock
    lock.lock();
  }
}

void StepLoop::select_locked(Clock::time_point now, Clock::time_point& wake) {
  ready_.clear();
  Clock::time_point oldest = Clock::time_point::max();
  Clock::time_point next_paced = Clock::time_point::max();
  size_t awaiting_writes = 0;  // unpaced sessions that will be due once their write completes
  for (auto& [key, s] : sessions_) {
    if (s->paused_ || s->ended_) continue;
    const bool due = s->options_.fps > 0 ? s->due_ <= now
                                          : (s->writable_ || !s->options_.flow_controlled);
    if (due) {
      ready_.push_back(s.get());
      oldest = std::min(oldest, s->due_);
    } else if (s->options_.fps > 0) {
      next_paced = std::min(next_paced, s->due_);
    } else {
      ++awaiting_writes;
    }
  }
  awaiting_writes_ = awaiting_writes;
  ready_unpaced_ = ready_.size();
  if (ready_.empty()) {
    wake = next_paced;
    return;
  }
  // Wait for the batch to fill while more sessions are about to become due, but never let the
  // oldest due frame wait longer than max_queue_delay.
  const Clock::time_point deadline = oldest + max_delay_;
  const bool more_coming = awaiting_writes > 0 || next_paced <= deadline;
  if (ready_.size() < max_batch_ && now < deadline && more_coming) {
    wake = std::min(deadline, next_paced);
    return;
  }
  if (ready_.size() > max_batch_) {
    std::nth_element(ready_.begin(), ready_.begin() + max_batch_, ready_.end(),
                     [](const Session* a, const Session* b) { return a->due_ < b->due_; });
    ready_.resize(max_batch_);
  }
  for (Session* s : ready_) {
    if (s->pending_state_) {
      if (s->pending_keep_rng_) s->pending_state_->rng = s->state_.rng;  // the same character's noise
      if (s->steered_) s->pending_state_->control = s->state_.control;  // a client's target holds
      s->pending_state_->noise_scale = s->state_.noise_scale;
      s->state_ = std::move(*s->pending_state_);
      s->pending_state_.reset();
      s->show_current_ = true;
    }
    if (s->pending_noise_) {
      s->state_.noise_scale = *s->pending_noise_;
      s->pending_noise_.reset();
    }
    // Controls due by this frame steer the step that makes it.
    Clock::time_point commanded{};
    auto& controls = s->controls_;
    size_t applied = 0;
    for (; applied < controls.size() && controls[applied].frame <= s->next_index_; ++applied) {
      apply_control(*s->model_->info().control, controls[applied].request, s->state_.control);
      commanded = std::max(commanded, controls[applied].received);
      s->steered_ = true;
    }
    controls.erase(controls.begin(), controls.begin() + applied);
    Entry e{sessions_.at(s), s->next_index_++, s->due_, s->show_current_, false, commanded};
    s->show_current_ = false;
    e.last = s->options_.max_frames > 0 && e.index + 1 >= s->options_.max_frames;
    if (e.last) s->ended_ = true;
    if (s->options_.fps > 0) {
      s->due_ += period_of(s->options_.fps);
      // Far behind (overload, a stall): restart the timeline instead of bursting to catch up.
      if (s->due_ + std::chrono::seconds(1) < now) s->due_ = next_on_grid(now, s->options_.fps, s->slot_);
    } else if (s->options_.flow_controlled) {
      s->writable_ = false;
      ++awaiting_writes_;
    } else {
      s->due_ = now;
    }
    batch_.push_back(std::move(e));
  }
  ready_unpaced_ = 0;  // the rest (beyond max_batch) are picked as soon as this batch is done
}

void StepLoop::execute() {
  const auto start = Clock::now();
  const size_t n = batch_.size();
  if (values_.size() < n) values_.resize(n);
  errors_.assign(n, std::string());  // empty strings: no allocation
  // Seed frames (start, reseed) show the current pose; the rest step, one step per model version
  // (positions sorted by model, so each version's sessions are one run of stepping_).
  stepping_.clear();
  for (size_t i = 0; i < n; ++i) {
    Session& s = *batch_[i].session;
    if (batch_[i].show_current) {
      try {
        values_[i] = s.model_->generator->output(s.state_);
      } catch (const std::exception& e) {
        errors_[i] = e.what();
      }
    } else {
      stepping_.push_back(i);
    }
    if (metrics_)
      metrics_->queue_delay_seconds.Observe(std::chrono::duration<double>(start - batch_[i].due).count());
  }
  const auto model_of = [this](size_t i) { return batch_[i].session->model_.get(); };
  std::sort(stepping_.begin(), stepping_.end(), [&](size_t a, size_t b) {
    return std::make_pair(model_of(a), a) < std::make_pair(model_of(b), b);
  });
  for (size_t begin = 0, end = 0; begin < stepping_.size(); begin = end) {
    const LoadedModel* model = model_of(stepping_[begin]);
    for (end = begin; end < stepping_.size() && model_of(stepping_[end]) == model;) ++end;
    states_.clear();
    for (size_t k = begin; k < end; ++k) states_.push_back(&batch_[stepping_[k]].session->state_);
    const auto t0 = Clock::now();
    try {
      model->generator->step(states_, step_out_);
      if (step_out_.size() != states_.size()) throw std::runtime_error("generator returned a short batch");
      // Swapped, not moved: both pools keep their buffers for the next tick.
      for (size_t k = begin; k < end; ++k) values_[stepping_[k]].swap(step_out_[k - begin]);
    } catch (const std::exception& e) {
      spdlog::error("step of model {} failed for {} sessions: {}", model->version, end - begin,
                    e.what());
      for (size_t k = begin; k < end; ++k) errors_[stepping_[k]] = e.what();
    }
    if (metrics_) {
      metrics_->step_seconds.Observe(std::chrono::duration<double>(Clock::now() - t0).count());
      metrics_->batch_size.Observe(static_cast<double>(end - begin));
    }
  }
  transform_outputs();
  // Counted before the frames are handed on: a client that has seen its session end must find
  // every frame of it in /metrics.
  size_t produced = 0;
  for (size_t i = 0; i < n; ++i) produced += errors_[i].empty() ? 1 : 0;
  if (metrics_) metrics_->frames_generated.Increment(static_cast<double>(produced));
  for (size_t i = 0; i < n; ++i) {
    Entry& e = batch_[i];
    auto sink = e.session->sink_.lock();
    if (!errors_[i].empty()) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        e.session->ended_ = true;
      }
      if (sink) sink->on_end(true, errors_[i]);
      continue;
    }
    if (!sink) continue;
    const bool in_place = e.session->output_ && e.session->output_->space().root == RootMode::kInPlace;
    sink->on_frame(GeneratedFrame{e.index, values_[i], e.due, e.session->options_.fps > 0,
                                  in_place ? &root_motion_[i] : nullptr, e.commanded});
    if (e.last) sink->on_end(false, "");
  }
  if (after_frames_) after_frames_();
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& e : batch_)
    if (e.session->ended_) sessions_.erase(e.session.get());
}

void StepLoop::transform_outputs() {
  const size_t n = batch_.size();
  if (root_motion_.size() < n) root_motion_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    Session& s = *batch_[i].session;
    if (!s.output_ || !errors_[i].empty()) continue;
    try {
      s.output_->apply(values_[i], batch_[i].show_current, root_motion_[i]);
    } catch (const std::exception& e) {
      errors_[i] = e.what();
    }
  }
}

Scheduler::Scheduler(int threads, int max_batch, double max_queue_delay_ms, Metrics* metrics,
                     std::function<void()> after_frames) {
  for (int i = 0; i < std::max(1, threads); ++i)
    loops_.push_back(std::make_unique<StepLoop>(max_batch, max_queue_delay_ms, metrics, after_frames));
}

size_t Scheduler::least_loaded() const {
  size_t best = 0, fewest = loops_[0]->size();
  for (size_t i = 1; i < loops_.size() && fewest > 0; ++i)
    if (const size_t n = loops_[i]->size(); n < fewest) best = i, fewest = n;
  return best;
}

void Scheduler::add(const std::shared_ptr<Session>& s) {
  const void* group = s->options_.group;
  if (group == nullptr) return add(std::vector{s});
  std::lock_guard<std::mutex> lock(add_mu_);
  Placement& p = groups_[group];
  if (p.sessions == 0 || p.sessions == kGroupPlacement) {
    p.loop = least_loaded();
    p.slot = loops_[p.loop]->take_slot();
    p.sessions = 0;
  }
  ++p.sessions;
  s->loop_ = p.loop;
  loops_[p.loop]->add({s}, p.slot);
}

void Scheduler::add(const std::vector<std::shared_ptr<Session>>& sessions) {
  std::lock_guard<std::mutex> lock(add_mu_);
  const size_t best = least_loaded();
  for (const auto& s : sessions) s->loop_ = best;
  loops_[best]->add(sessions);
}

void Scheduler::forget_group(const void* group) {
  std::lock_guard<std::mutex> lock(add_mu_);
  groups_.erase(group);
}

size_t Scheduler::size() const {
  size_t n = 0;
  for (const auto& l : loops_) n += l->size();
  return n;
}

void Scheduler::stop() {
  for (auto& l : loops_) l->stop();
}

}  // namespace motion::server
