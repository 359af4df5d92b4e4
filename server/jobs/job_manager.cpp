#include "server/jobs/job_manager.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "model/data/error.h"
#include "server/engine/errors.h"
#include "server/jobs/job_process.h"
#include "server/jobs/job_request.h"

namespace fs = std::filesystem;

namespace motion::server {
namespace {

constexpr size_t kErrorTail = 4096;  // bytes of a failed child's stderr kept in its record

double now_unix() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string new_id() {
  static std::mt19937_64 rng(std::random_device{}());
  char buf[64];
  std::snprintf(buf, sizeof buf, "job-%lld-%04x",
                static_cast<long long>(now_unix() * 1000), static_cast<unsigned>(rng() & 0xffff));
  return buf;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("the job wrote no " + path.filename().string());
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The step of the checkpoint in WORK/run (0 when there is none): a child that outlived its
// server checkpointed on SIGTERM after the last record was written.
int64_t checkpoint_step(const std::string& work_dir) {
  std::ifstream in(fs::path(work_dir) / "run" / "manifest.json");
  const auto manifest = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (manifest.is_discarded() || !manifest.is_object()) return 0;
  return manifest.value("training", nlohmann::json::object()).value("step", int64_t{0});
}

}  // namespace

JobManager::JobManager(const ServerConfig& config, prometheus::Registry& registry,
                       std::function<void(const std::string&)> activate)
    : config_(config), activate_(std::move(activate)), store_(config.state_dir), metrics_(registry) {
  for (JobRecord& r : store_.load()) {
    const std::string id = r.job.id();
    if (r.job.state() == v1::JOB_STATE_RUNNING) {
      if (r.pid && end_orphan(r.pid, r.pid_start, config_.job_cancel_grace_seconds))
        spdlog::warn("job {}: ended its child {} left by a server that stopped", id, r.pid);
      r.job.set_ended_unix(now_unix());
      r.pid = 0;
      r.pid_start = 0;
      if (!r.job.result_version().empty()) {  // registered; stopped while gating it
        r.job.set_state(v1::JOB_STATE_SUCCEEDED);
        r.job.set_gate("the server stopped during the gate; not activated");
        spdlog::info("job {} succeeded (its gate was stopped by the restart)", id);
      } else {
        r.job.set_state(v1::JOB_STATE_INTERRUPTED);
        if (r.job.kind() == v1::JOB_KIND_TRAINING)
          r.job.mutable_progress()->set_checkpoint_step(checkpoint_step(store_.work_dir(id)));
        spdlog::info("job {} interrupted (the server stopped while it ran); Resume continues it", id);
      }
      store_.save(r);
    }
    Entry& e = jobs_[id];
    e.record = std::move(r);
    e.work_dir = store_.work_dir(id);
    if (e.record.job.state() == v1::JOB_STATE_QUEUED) queue_.push_back(id);
  }
  std::lock_guard<std::mutex> lock(mu_);
  spdlog::info("jobs: {} records under {}, {} queued", jobs_.size(), config_.state_dir, queue_.size());
  launch_ready_locked();
  std::vector<const v1::Job*> all;
  for (const auto& [id, e] : jobs_) all.push_back(&e.record.job);
  metrics_.refresh(all);
}

JobManager::~JobManager() { shutdown(); }

void JobManager::shutdown() {
  std::unique_lock<std::mutex> lock(mu_);
  if (!shutting_down_) {
    shutting_down_ = true;
    for (auto& [id, e] : jobs_)
      if (e.record.job.state() == v1::JOB_STATE_RUNNING) terminate_locked(e);
  }
  idle_.wait(lock, [&] { return monitors_ == 0; });
}

JobManager::Entry& JobManager::find_locked(const std::string& id) {
  return const_cast<Entry&>(static_cast<const JobManager*>(this)->find_locked(id));
}

const JobManager::Entry& JobManager::find_locked(const std::string& id) const {
  if (id.empty()) throw InvalidArgument("id: required");
  auto it = jobs_.find(id);
  if (it == jobs_.end()) throw NotFound("id: no job '" + id.substr(0, 80) + "'");
  return it->second;
}

void JobManager::check_capacity_locked() const {
  if (shutting_down_) throw Unavailable("the server is shutting down");
  if (running_ >= config_.max_running_jobs &&
      queue_.size() >= static_cast<size_t>(config_.max_queued_jobs))
    throw ResourceExhausted("queue: " + std::to_string(queue_.size()) +
                            " jobs are waiting already (max_queued_jobs " +
                            std::to_string(config_.max_queued_jobs) + ")");
}

v1::Job JobManager::start_training(const v1::StartTrainingRequest& request) {
  std::lock_guard<std::mutex> lock(mu_);
  check_version_name("version", request.version());
  std::error_code ec;
  const fs::path target = fs::path(config_.models_root) / request.version();
  if (fs::exists(fs::symlink_status(target, ec)))
    throw AlreadyExists("version: '" + request.version() + "' exists under the models root");
  for (const auto& [id, e] : jobs_) {
    const v1::Job& j = e.record.job;
    if (j.kind() == v1::JOB_KIND_TRAINING && j.training().version() == request.version() &&
        j.state() != v1::JOB_STATE_SUCCEEDED && j.state() != v1::JOB_STATE_FAILED)
      throw AlreadyExists("version: job " + id + " (" + state_name(j.state()) + ") will write '" +
                          request.version() + "'");
  }
  v1::Job job;
  job.set_id(new_id());
  job.set_kind(v1::JOB_KIND_TRAINING);
  *job.mutable_training() = request;
  const std::string work = store_.work_dir(job.id());
  try {
    prepare_training(config_, request, (fs::path(work) / "config.toml").string());
    check_capacity_locked();  // after the fields: a bad request hears what is wrong with it
  } catch (...) {
    fs::remove_all(work, ec);
    throw;
  }
  return add_locked(std::move(job), work);
}

v1::Job JobManager::start_evaluation(const v1::StartEvaluationRequest& request) {
  std::lock_guard<std::mutex> lock(mu_);
  check_evaluation(config_, request);
  check_capacity_locked();
  v1::Job job;
  job.set_id(new_id());
  job.set_kind(v1::JOB_KIND_EVALUATION);
  *job.mutable_evaluation() = request;
  const std::string work = store_.work_dir(job.id());
  return add_locked(std::move(job), work);
}

v1::Job JobManager::add_locked(v1::Job job, const std::string& work_dir) {
  job.set_created_unix(now_unix());
  const std::string id = job.id();
  Entry& e = jobs_[id];
  e.record.job = std::move(job);
  e.work_dir = work_dir;
  spdlog::info("job {}: {} queued", id, kind_name(e.record.job.kind()));
  queue_locked(e);
  launch_ready_locked();
  return e.record.job;
}

void JobManager::queue_locked(Entry& e) {
  e.record.job.set_state(v1::JOB_STATE_QUEUED);
  e.record.job.clear_error();
  e.record.job.set_ended_unix(0);
  queue_.push_back(e.record.job.id());
  changed_locked(e, true);
}

void JobManager::launch_ready_locked() {
  while (!shutting_down_ && running_ < config_.max_running_jobs && !queue_.empty()) {
    Entry& e = jobs_.at(queue_.front());
    queue_.erase(queue_.begin());
    v1::Job& job = e.record.job;
    job.set_state(v1::JOB_STATE_RUNNING);
    job.set_started_unix(now_unix());
    job.set_attempts(job.attempts() + 1);
    e.cancel_requested = false;
    e.kill_at.reset();
    ++running_;
    ++monitors_;
    metrics_.started(job.kind());
    changed_locked(e, true);
    // The monitor spawns the child itself: the child's PR_SET_PDEATHSIG follows this thread.
    std::thread(&JobManager::run, this, job.id()).detach();
  }
}

void JobManager::changed_locked(Entry& e, bool persist) {
  if (persist) {
    try {
      store_.save(e.record);
    } catch (const std::exception& ex) {
      spdlog::error("job {}: {}", e.record.job.id(), ex.what());
    }
  }
  std::vector<const v1::Job*> all;
  for (const auto& [id, entry] : jobs_) all.push_back(&entry.record.job);
  metrics_.refresh(all);
  for (const auto& [token, listener] : listeners_)
    if (listener.first == e.record.job.id()) listener.second(e.record.job);
}

void JobManager::terminate_locked(Entry& e) {
  if (e.record.pid > 0) kill(e.record.pid, SIGTERM);  // else run() sends it once spawned
  if (!e.kill_at)
    e.kill_at = std::chrono::steady_clock::now() +
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(config_.job_cancel_grace_seconds));
}

void JobManager::run(std::string id) {
  ChildSpec spec;
  std::string error;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const Entry& e = jobs_.at(id);
    const v1::Job& job = e.record.job;
    try {
      if (job.kind() == v1::JOB_KIND_TRAINING)
        spec = training_child(config_, job.training(), e.work_dir,
                              fs::exists(fs::path(e.work_dir) / "run" / "manifest.json"));
      else
        spec = evaluation_child(config_, job.evaluation(), e.work_dir);
    } catch (const std::exception& ex) {
      error = ex.what();
    }
  }
  Child child;
  if (error.empty()) {
    try {
      child = spawn_child(spec);
    } catch (const std::exception& ex) {
      error = ex.what();
    }
  }
  if (!error.empty()) {
    finish(id, -1, error);
    return;
  }
  spdlog::info("job {}: {} started (pid {})", id, spec.program, child.pid);
  finish(id, follow(id, child, /*progress=*/true), "");
}

int JobManager::follow(const std::string& id, const Child& child, bool progress) {
  auto kill_when_due = [&] {
    std::lock_guard<std::mutex> lock(mu_);
    Entry& e = jobs_.at(id);
    if (e.kill_at && std::chrono::steady_clock::now() >= *e.kill_at) {
      spdlog::warn("job {}: no exit within the grace period, SIGKILL", id);
      kill(child.pid, SIGKILL);
      e.kill_at.reset();
    }
  };
  {
    std::lock_guard<std::mutex> lock(mu_);
    Entry& e = jobs_.at(id);
    e.record.pid = child.pid;
    e.record.pid_start = child.start_time;
    changed_locked(e, true);
    if (e.cancel_requested || shutting_down_) terminate_locked(e);
  }
  std::string pending;
  char chunk[4096];
  for (;;) {
    pollfd p{child.stdout_fd, POLLIN, 0};
    const int ready = poll(&p, 1, 200);
    if (ready < 0 && errno != EINTR) break;
    if (ready > 0) {
      const ssize_t n = read(child.stdout_fd, chunk, sizeof chunk);
      if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) break;
      if (n > 0) pending.append(chunk, static_cast<size_t>(n));
      for (size_t nl; (nl = pending.find('\n')) != std::string::npos; pending.erase(0, nl + 1)) {
        if (!progress) continue;
        std::lock_guard<std::mutex> lock(mu_);
        handle_line(jobs_.at(id), pending.substr(0, nl));
      }
    }
    kill_when_due();
  }
  close(child.stdout_fd);
  int status = 0;
  for (;;) {
    const pid_t got = waitpid(child.pid, &status, WNOHANG);
    if (got == child.pid || (got < 0 && errno != EINTR)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    kill_when_due();
  }
  std::lock_guard<std::mutex> lock(mu_);
  Entry& e = jobs_.at(id);
  e.record.pid = 0;
  e.record.pid_start = 0;
  e.kill_at.reset();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

void JobManager::gate_and_activate(const std::string& id) {
  std::string version, work_dir;
  ChildSpec spec;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const Entry& e = jobs_.at(id);
    version = e.record.job.training().version();
    work_dir = e.work_dir;
    spec = gate_child(config_, e.record.job.training(), work_dir);
  }
  bool activated = false;
  std::string gate;
  try {
    const int code = follow(id, spawn_child(spec), /*progress=*/false);
    const std::string table = file_tail((fs::path(work_dir) / "gate" / "gate.md").string(), 65536);
    if (code == 0) {
      activate_(version);
      activated = true;
      gate = table;
    } else if (code == 1 && !table.empty()) {
      gate = "a bar failed; not activated\n" + table;
    } else {
      gate = "the gate did not run (exit code " + std::to_string(code) + "); not activated\n" +
             file_tail((fs::path(work_dir) / "stderr.log").string(), kErrorTail);
    }
  } catch (const std::exception& ex) {
    gate = std::string("not activated: ") + ex.what();
  }
  std::lock_guard<std::mutex> lock(mu_);
  v1::Job& job = jobs_.at(id).record.job;
  job.set_activated(activated);
  job.set_gate(gate);
}

void JobManager::handle_line(Entry& e, const std::string& line) {
  const auto j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return;
  const std::string event = j.value("event", "");
  v1::JobProgress* p = e.record.job.mutable_progress();
  if (event == "progress") {
    p->set_step(j.value("step", int64_t{0}));
    p->set_steps(j.value("steps", int64_t{0}));
    p->set_pairs_per_s(j.value("pairs_per_s", 0.0));
    p->set_eta_s(j.value("eta_s", 0.0));
    p->mutable_losses()->clear();
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key().rfind("loss_", 0) == 0 && it->is_number())
        (*p->mutable_losses())[it.key()] = it->get<double>();
    changed_locked(e, false);
  } else if (event == "validation") {
    p->mutable_validation()->clear();
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key() != "step" && it->is_number())
        (*p->mutable_validation())[it.key()] = it->get<double>();
    changed_locked(e, false);
  } else if (event == "checkpoint") {
    p->set_checkpoint_step(j.value("step", int64_t{0}));
    changed_locked(e, true);
  }
}

void JobManager::finish(const std::string& id, int exit_code, const std::string& error) {
  std::unique_lock<std::mutex> lock(mu_);
  Entry& e = jobs_.at(id);
  v1::Job& job = e.record.job;
  job.set_exit_code(exit_code);
  v1::JobState state = v1::JOB_STATE_SUCCEEDED;
  if (e.cancel_requested) {
    state = v1::JOB_STATE_CANCELLED;
  } else if (shutting_down_) {
    state = v1::JOB_STATE_INTERRUPTED;
  } else if (!error.empty()) {
    state = v1::JOB_STATE_FAILED;
    job.set_error(error);
  } else if (exit_code != 0) {
    state = v1::JOB_STATE_FAILED;
    const std::string tail = file_tail((fs::path(e.work_dir) / "stderr.log").string(), kErrorTail);
    job.set_error(tail.empty() ? "exited with code " + std::to_string(exit_code) : tail);
  } else {
    // The result is written outside the lock (a checkpoint copy can take a while); the entry
    // stays RUNNING meanwhile, so nothing else touches these fields.
    lock.unlock();
    std::string result_error, report_json, report_md;
    try {
      if (job.kind() == v1::JOB_KIND_TRAINING) {
        install_version(e);
      } else {
        report_json = read_text(fs::path(e.work_dir) / "report" / "report.json");
        report_md = read_text(fs::path(e.work_dir) / "report" / "report.md");
      }
    } catch (const std::exception& ex) {
      result_error = ex.what();
    }
    lock.lock();
    if (!result_error.empty()) {
      state = v1::JOB_STATE_FAILED;
      job.set_error(result_error);
    } else if (job.kind() == v1::JOB_KIND_TRAINING) {
      job.set_result_version(job.training().version());
      if (job.training().activate()) {
        changed_locked(e, true);  // registered: a restart during the gate must not train again
        lock.unlock();
        gate_and_activate(id);
        lock.lock();
      }
    } else {
      job.set_report_json(report_json);
      job.set_report_markdown(report_md);
      job.set_report_dir(fs::absolute(fs::path(e.work_dir) / "report").string());
    }
  }
  job.set_state(state);
  job.set_ended_unix(now_unix());
  spdlog::info("job {}: {} (exit code {})", id, state_name(state), exit_code);
  --running_;
  metrics_.ended(job, job.ended_unix() - job.started_unix());
  changed_locked(e, true);
  launch_ready_locked();
  --monitors_;
  idle_.notify_all();
}

// Copied next to the versions under a hidden name (the registry skips those), then renamed in
// with RENAME_NOREPLACE: the version appears whole or not at all and never replaces another.
void JobManager::install_version(const Entry& e) {
  const std::string& version = e.record.job.training().version();
  const fs::path run = fs::path(e.work_dir) / "run";
  if (!fs::exists(run / "manifest.json")) throw std::runtime_error("the run wrote no checkpoint");
  const fs::path root = config_.models_root;
  const fs::path incoming = root / (".incoming-" + e.record.job.id());
  const fs::path target = root / version;
  fs::remove_all(incoming);
  fs::copy(run, incoming, fs::copy_options::recursive);
  fsync_tree(incoming.string());
  if (renameat2(AT_FDCWD, incoming.c_str(), AT_FDCWD, target.c_str(), RENAME_NOREPLACE) != 0) {
    const int err = errno;
    std::error_code ec;
    fs::remove_all(incoming, ec);
    throw std::runtime_error(
        "version: cannot register '" + version + "': " +
        (err == EEXIST ? std::string("it appeared under the models root meanwhile (not replaced)")
                       : std::string(std::strerror(err))) +
        "; the checkpoint stays in " + run.string());
  }
  fsync_dir(root.string());
  fs::remove_all(run);
  spdlog::info("job {}: registered version {}", e.record.job.id(), version);
}

v1::Job JobManager::get(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  return find_locked(id).record.job;
}

std::vector<v1::Job> JobManager::list(v1::JobState state, v1::JobKind kind) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<v1::Job> out;
  for (const auto& [id, e] : jobs_) {
    const v1::Job& j = e.record.job;
    if ((state != v1::JOB_STATE_UNSPECIFIED && j.state() != state) ||
        (kind != v1::JOB_KIND_UNSPECIFIED && j.kind() != kind))
      continue;
    out.push_back(j);
    out.back().clear_report_json();
    out.back().clear_report_markdown();
  }
  std::sort(out.begin(), out.end(), [](const v1::Job& a, const v1::Job& b) {
    return a.created_unix() != b.created_unix() ? a.created_unix() < b.created_unix() : a.id() < b.id();
  });
  return out;
}

std::optional<v1::Job> JobManager::latest_evaluation(const std::string& version) const {
  std::lock_guard<std::mutex> lock(mu_);
  const v1::Job* latest = nullptr;
  for (const auto& [id, e] : jobs_) {
    const v1::Job& j = e.record.job;
    if (j.kind() == v1::JOB_KIND_EVALUATION && j.state() == v1::JOB_STATE_SUCCEEDED &&
        j.evaluation().version() == version && (!latest || j.ended_unix() > latest->ended_unix()))
      latest = &j;
  }
  return latest ? std::optional<v1::Job>(*latest) : std::nullopt;
}

v1::Job JobManager::cancel(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  Entry& e = find_locked(id);
  v1::Job& job = e.record.job;
  switch (job.state()) {
    case v1::JOB_STATE_QUEUED:
      queue_.erase(std::find(queue_.begin(), queue_.end(), id));
      [[fallthrough]];
    case v1::JOB_STATE_INTERRUPTED:
      job.set_state(v1::JOB_STATE_CANCELLED);
      job.set_ended_unix(now_unix());
      changed_locked(e, true);
      break;
    case v1::JOB_STATE_RUNNING:
      if (!e.cancel_requested) {
        e.cancel_requested = true;
        terminate_locked(e);
        spdlog::info("job {}: cancel requested (SIGTERM)", id);
      }
      break;
    default:
      throw FailedPrecondition("id: job " + id + " has already ended (" + state_name(job.state()) + ")");
  }
  return job;
}

v1::Job JobManager::resume(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  Entry& e = find_locked(id);
  const v1::JobState state = e.record.job.state();
  if (state != v1::JOB_STATE_INTERRUPTED && state != v1::JOB_STATE_CANCELLED)
    throw FailedPrecondition("id: job " + id + " is " + state_name(state) +
                             "; only interrupted or cancelled jobs resume");
  check_capacity_locked();
  spdlog::info("job {}: resumed", id);
  queue_locked(e);
  launch_ready_locked();
  return e.record.job;
}

uint64_t JobManager::subscribe(const std::string& id, Listener listener) {
  std::lock_guard<std::mutex> lock(mu_);
  const Entry& e = find_locked(id);
  const uint64_t token = next_token_++;
  listener(e.record.job);
  listeners_.emplace(token, std::make_pair(id, std::move(listener)));
  return token;
}

void JobManager::unsubscribe(uint64_t token) {
  std::lock_guard<std::mutex> lock(mu_);
  listeners_.erase(token);
}

}  // namespace motion::server
