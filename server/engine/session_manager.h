#pragma once
// The live Stream sessions: the session cap, lookup by id (tests, shutdown) and the idle sweep.
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/engine/live_session.h"

namespace motion::server {

class SessionManager {
 public:
  SessionManager(size_t max_sessions, double idle_timeout_seconds);
  ~SessionManager();
  SessionManager(const SessionManager&) = delete;
  SessionManager& operator=(const SessionManager&) = delete;

  // A fresh id, unique within this process and (by its random prefix) across replicas.
  std::string next_id();
  // False at the session cap.
  bool add(const std::string& id, std::shared_ptr<LiveSession> call);
  void remove(const std::string& id);
  size_t size() const;
  std::shared_ptr<LiveSession> find(const std::string& id) const;
  std::vector<std::shared_ptr<LiveSession>> all() const;

 private:
  void sweep();

  const size_t max_sessions_;
  const std::chrono::steady_clock::duration idle_timeout_;
  const std::string prefix_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  uint64_t counter_ = 0;
  std::map<std::string, std::shared_ptr<LiveSession>> calls_;
  std::thread sweeper_;
};

}  // namespace motion::server
