#pragma once
// The jobs: a queue in front of at most max_running_jobs child processes, one monitor thread per
// running child (it reads the JSON progress lines, enforces the cancel grace period and records
// the end), durable records, and listeners for Watch.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "motion/v1/jobs.pb.h"
#include "server/jobs/job_metrics.h"
#include "server/jobs/job_process.h"
#include "server/jobs/job_store.h"
#include "server/operations/config.h"

namespace motion::server {

class JobManager {
 public:
  // Loads the records under config.state_dir. A job recorded RUNNING belonged to a server that
  // stopped without ending it: its child, if still alive (same pid and start time), is ended
  // (SIGTERM: motion-train checkpoints; SIGKILL after the grace period), and the job becomes
  // INTERRUPTED (or SUCCEEDED when it had registered its version and was gating it). QUEUED jobs
  // queue again. `activate` makes a version the active one (a training job's `activate`).
  JobManager(const ServerConfig& config, prometheus::Registry& registry,
             std::function<void(const std::string&)> activate);
  ~JobManager();
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  // Each throws InvalidArgument / NotFound / AlreadyExists / ResourceExhausted /
  // FailedPrecondition naming the request field.
  v1::Job start_training(const v1::StartTrainingRequest& request);
  v1::Job start_evaluation(const v1::StartEvaluationRequest& request);
  v1::Job get(const std::string& id) const;
  std::vector<v1::Job> list(v1::JobState state, v1::JobKind kind) const;
  // The newest SUCCEEDED evaluation of `version`, if any.
  std::optional<v1::Job> latest_evaluation(const std::string& version) const;
  v1::Job cancel(const std::string& id);
  v1::Job resume(const std::string& id);

  // Calls `listener` with the job now and after every change (under the manager's lock: it
  // must not block or call back in). Returns a token for unsubscribe(); NotFound.
  using Listener = std::function<void(const v1::Job&)>;
  uint64_t subscribe(const std::string& id, Listener listener);
  // After it returns the listener is never called again.
  void unsubscribe(uint64_t token);

  // SIGTERM to the running children (SIGKILL after the grace period), which end INTERRUPTED;
  // queued jobs stay queued for the next start. Idempotent.
  void shutdown();

 private:
  struct Entry {
    JobRecord record;
    std::string work_dir;
    bool cancel_requested = false;
    std::optional<std::chrono::steady_clock::time_point> kill_at;  // SIGKILL then
  };

  Entry& find_locked(const std::string& id);
  const Entry& find_locked(const std::string& id) const;
  v1::Job add_locked(v1::Job job, const std::string& work_dir);
  void check_capacity_locked() const;
  void queue_locked(Entry& entry);
  void launch_ready_locked();
  // Persists (when asked), refreshes the metrics and tells the listeners.
  void changed_locked(Entry& entry, bool persist);
  void terminate_locked(Entry& entry);
  // The monitor thread of one run.
  void run(std::string id);
  // Records `child` as the job's process, reads its stdout (progress lines when `progress`),
  // enforces the SIGKILL deadline and reaps it; returns its exit code (-signal).
  int follow(const std::string& id, const Child& child, bool progress);
  // `motion-eval gate` of a registered version, then the activation if it passed; sets the
  // job's `activated` and `gate`.
  void gate_and_activate(const std::string& id);
  void handle_line(Entry& entry, const std::string& line);
  // After the child exited (or `error`: could not start): the job's end state, its result
  // installed.
  void finish(const std::string& id, int exit_code, const std::string& error);
  void install_version(const Entry& entry);

  const ServerConfig& config_;
  std::function<void(const std::string&)> activate_;
  JobStore store_;
  JobMetrics metrics_;
  mutable std::mutex mu_;
  std::condition_variable idle_;                  // monitors_ reached 0
  std::map<std::string, Entry> jobs_;
  std::vector<std::string> queue_;                // QUEUED ids in order
  int running_ = 0;
  int monitors_ = 0;                              // monitor threads alive
  bool shutting_down_ = false;
  uint64_t next_token_ = 1;
  std::map<uint64_t, std::pair<std::string, Listener>> listeners_;
};

}  // namespace motion::server
