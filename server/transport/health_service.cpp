#include "server/transport/health_service.h"

namespace motion::server {

using grpc::health::v1::HealthCheckRequest;
using grpc::health::v1::HealthCheckResponse;

// One Watch call: writes the current status, then each change (latest wins while a write is
// in flight).
class HealthService::Watcher : public grpc::ServerWriteReactor<HealthCheckResponse> {
 public:
  Watcher(HealthService& owner, std::string service) : owner_(owner), service_(std::move(service)) {}

  void push(Status status, bool end) {
    std::unique_lock<std::mutex> lock(mu_);
    if (finished_) return;
    if (end) ending_ = true;
    if (status != last_sent_) pending_ = status;
    pump(lock);
  }

 private:
  void pump(std::unique_lock<std::mutex>& lock) {
    if (writing_ || finished_) return;
    if (pending_ >= 0) {
      response_.set_status(static_cast<Status>(pending_));
      last_sent_ = pending_;
      pending_ = -1;
      writing_ = true;
      lock.unlock();
      StartWrite(&response_);
      return;
    }
    if (ending_) {
      finished_ = true;
      lock.unlock();
      Finish(grpc::Status::OK);
    }
  }
  void OnWriteDone(bool ok) override {
    std::unique_lock<std::mutex> lock(mu_);
    writing_ = false;
    if (!ok) ending_ = true;
    pump(lock);
  }
  void OnCancel() override {
    std::unique_lock<std::mutex> lock(mu_);
    ending_ = true;
    pending_ = -1;
    pump(lock);
  }
  void OnDone() override {
    owner_.forget(this);
    auto self = std::move(self_);  // may be the last reference: nothing may follow
  }

  HealthService& owner_;
  const std::string service_;
  std::shared_ptr<Watcher> self_;  // released in OnDone
  std::mutex mu_;
  HealthCheckResponse response_;
  int pending_ = -1;
  int last_sent_ = -1;
  bool writing_ = false;
  bool ending_ = false;
  bool finished_ = false;

  friend class HealthService;
};

HealthService::HealthService()
    : services_{"", "motion.v1.MotionSynthesis", "motion.v1.Models"} {}

HealthService::Status HealthService::status_of(const std::string& service) const {
  if (!services_.count(service)) return HealthCheckResponse::SERVICE_UNKNOWN;
  return serving_ ? HealthCheckResponse::SERVING : HealthCheckResponse::NOT_SERVING;
}

void HealthService::set_serving(bool serving) {
  notify([&] {
    if (shut_down_) serving = false;
    serving_ = serving;
  });
}

void HealthService::shutdown() {
  notify([&] {
    shut_down_ = true;
    serving_ = false;
  });
}

void HealthService::notify(const std::function<void()>& change) {
  std::vector<std::pair<std::shared_ptr<Watcher>, Status>> targets;
  bool end;
  {
    std::lock_guard<std::mutex> lock(mu_);
    change();
    end = shut_down_;
    for (const auto& [key, w] : watchers_) targets.emplace_back(w, status_of(w->service_));
  }
  // Outside the lock: a write or Finish may run reactions (and OnDone) inline.
  for (auto& [w, status] : targets) w->push(status, end);
}

void HealthService::forget(Watcher* w) {
  std::lock_guard<std::mutex> lock(mu_);
  watchers_.erase(w);
}

grpc::ServerUnaryReactor* HealthService::Check(grpc::CallbackServerContext* ctx,
                                               const HealthCheckRequest* request,
                                               HealthCheckResponse* response) {
  auto* reactor = ctx->DefaultReactor();
  Status status;
  {
    std::lock_guard<std::mutex> lock(mu_);
    status = status_of(request->service());
  }
  if (status == HealthCheckResponse::SERVICE_UNKNOWN) {
    reactor->Finish({grpc::StatusCode::NOT_FOUND, "unknown service '" + request->service() + "'"});
  } else {
    response->set_status(status);
    reactor->Finish(grpc::Status::OK);
  }
  return reactor;
}

grpc::ServerWriteReactor<HealthCheckResponse>* HealthService::Watch(
    grpc::CallbackServerContext* ctx, const HealthCheckRequest* request) {
  auto w = std::make_shared<Watcher>(*this, request->service());
  w->self_ = w;
  Status status;
  bool end;
  {
    std::lock_guard<std::mutex> lock(mu_);
    watchers_[w.get()] = w;
    status = status_of(w->service_);
    end = shut_down_;
  }
  w->push(status, end);
  return w.get();
}

}  // namespace motion::server
