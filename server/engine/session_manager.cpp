#include "server/engine/session_manager.h"

#include <fmt/format.h>

#include <random>

namespace motion::server {

SessionManager::SessionManager(size_t max_sessions, double idle_timeout_seconds)
    : max_sessions_(max_sessions),
      idle_timeout_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(idle_timeout_seconds))),
      prefix_(fmt::format("{:08x}", std::random_device{}())),
      sweeper_([this] { sweep(); }) {}

SessionManager::~SessionManager() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  sweeper_.join();
}

std::string SessionManager::next_id() {
  std::lock_guard<std::mutex> lock(mu_);
  return fmt::format("{}-{}", prefix_, ++counter_);
}

bool SessionManager::add(const std::string& id, std::shared_ptr<LiveSession> call) {
  std::lock_guard<std::mutex> lock(mu_);
  if (calls_.size() >= max_sessions_) return false;
  calls_[id] = std::move(call);
  return true;
}

void SessionManager::remove(const std::string& id) {
  std::shared_ptr<LiveSession> call;  // released outside the lock
  std::lock_guard<std::mutex> lock(mu_);
  auto it = calls_.find(id);
  if (it == calls_.end()) return;
  call = std::move(it->second);
  calls_.erase(it);
}

size_t SessionManager::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return calls_.size();
}

std::shared_ptr<LiveSession> SessionManager::find(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = calls_.find(id);
  return it == calls_.end() ? nullptr : it->second;
}

std::vector<std::shared_ptr<LiveSession>> SessionManager::all() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::shared_ptr<LiveSession>> out;
  for (const auto& [id, call] : calls_) out.push_back(call);
  return out;
}

void SessionManager::sweep() {
  std::unique_lock<std::mutex> lock(mu_);
  const auto period = std::min<std::chrono::steady_clock::duration>(
      std::chrono::seconds(1), idle_timeout_ / 4 + std::chrono::milliseconds(1));
  while (!cv_.wait_for(lock, period, [this] { return stop_; })) {
    std::vector<std::shared_ptr<LiveSession>> calls;
    for (const auto& [id, call] : calls_) calls.push_back(call);
    lock.unlock();
    const auto now = std::chrono::steady_clock::now();
    for (auto& call : calls) call->cancel_if_idle(now, idle_timeout_);
    calls.clear();
    lock.lock();
  }
}

}  // namespace motion::server
