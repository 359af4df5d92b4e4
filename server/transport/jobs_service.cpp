#include "server/transport/jobs_service.h"

#include <mutex>
#include <optional>

#include "server/transport/status.h"

namespace motion::server {
namespace {

const grpc::Status kJobsOff(grpc::StatusCode::FAILED_PRECONDITION,
                            "jobs are off: the server has no state_dir");

bool terminal(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED ||
         s == v1::JOB_STATE_CANCELLED || s == v1::JOB_STATE_INTERRUPTED;
}

// Writes the job's snapshots, one write in flight: a slow reader gets the newest snapshot next,
// never a growing backlog. Ends after a terminal snapshot.
class WatchCall : public grpc::ServerWriteReactor<v1::Job> {
 public:
  WatchCall(JobManager& jobs, const std::string& id) : jobs_(jobs) {
    try {
      token_ = jobs_.subscribe(id, [this](const v1::Job& job) { on_job(job); });
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu_);
      finish_locked(current_exception_status());
    }
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
    if (!ok) finish_locked(grpc::Status(grpc::StatusCode::CANCELLED, "the client went away"));
    else if (next_) write_next_locked();
    else if (terminal(current_.state())) finish_locked(grpc::Status::OK);
  }
  void OnCancel() override {
    std::lock_guard<std::mutex> lock(mu_);
    finish_locked(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
  }
  void OnDone() override {
    if (token_) jobs_.unsubscribe(token_);
    delete this;
  }

 private:
  // Called by the manager under its lock.
  void on_job(const v1::Job& job) {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return;
    next_ = job;
    if (!writing_) write_next_locked();
  }
  void write_next_locked() {
    current_ = std::move(*next_);
    next_.reset();
    writing_ = true;
    StartWrite(&current_);
  }
  void finish_locked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    Finish(status);
  }

  JobManager& jobs_;
  uint64_t token_ = 0;
  std::mutex mu_;
  v1::Job current_;               // being written
  std::optional<v1::Job> next_;   // newest snapshot not yet written
  bool writing_ = false;
  bool finished_ = false;
};

}  // namespace

template <typename Body>
grpc::ServerUnaryReactor* JobsService::unary(grpc::CallbackServerContext* ctx, Body&& body) {
  auto* reactor = ctx->DefaultReactor();
  grpc::Status status = auth_.check(*ctx);
  if (status.ok() && !jobs_) status = kJobsOff;
  if (status.ok()) {
    try {
      body(*jobs_);
    } catch (...) {
      status = current_exception_status();
    }
  }
  reactor->Finish(status);
  return reactor;
}

grpc::ServerUnaryReactor* JobsService::StartTraining(grpc::CallbackServerContext* ctx,
                                                     const v1::StartTrainingRequest* request,
                                                     v1::Job* response) {
  return unary(ctx, [&](JobManager& jobs) { *response = jobs.start_training(*request); });
}

grpc::ServerUnaryReactor* JobsService::StartEvaluation(grpc::CallbackServerContext* ctx,
                                                       const v1::StartEvaluationRequest* request,
                                                       v1::Job* response) {
  return unary(ctx, [&](JobManager& jobs) { *response = jobs.start_evaluation(*request); });
}

grpc::ServerUnaryReactor* JobsService::Get(grpc::CallbackServerContext* ctx,
                                           const v1::GetJobRequest* request, v1::Job* response) {
  return unary(ctx, [&](JobManager& jobs) { *response = jobs.get(request->id()); });
}

grpc::ServerUnaryReactor* JobsService::List(grpc::CallbackServerContext* ctx,
                                            const v1::ListJobsRequest* request,
                                            v1::ListJobsResponse* response) {
  return unary(ctx, [&](JobManager& jobs) {
    for (auto& job : jobs.list(request->state(), request->kind())) *response->add_jobs() = std::move(job);
  });
}

grpc::ServerUnaryReactor* JobsService::Cancel(grpc::CallbackServerContext* ctx,
                                              const v1::CancelJobRequest* request,
                                              v1::Job* response) {
  return unary(ctx, [&](JobManager& jobs) { *response = jobs.cancel(request->id()); });
}

grpc::ServerUnaryReactor* JobsService::Resume(grpc::CallbackServerContext* ctx,
                                              const v1::ResumeJobRequest* request,
                                              v1::Job* response) {
  return unary(ctx, [&](JobManager& jobs) { *response = jobs.resume(request->id()); });
}

grpc::ServerWriteReactor<v1::Job>* JobsService::Watch(grpc::CallbackServerContext* ctx,
                                                      const v1::WatchJobRequest* request) {
  grpc::Status status = auth_.check(*ctx);
  if (status.ok() && !jobs_) status = kJobsOff;
  if (!status.ok()) {
    struct Refused : grpc::ServerWriteReactor<v1::Job> {
      explicit Refused(const grpc::Status& s) { Finish(s); }
      void OnDone() override { delete this; }
    };
    return new Refused(status);
  }
  return new WatchCall(*jobs_, request->id());
}

}  // namespace motion::server
