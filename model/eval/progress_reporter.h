#pragma once
// Renders progress events ({"event":"progress","step","steps",...} and others) as motion-train
// does: a bar with ETA on stdout when it is a terminal, JSON lines otherwise or when asked.
#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

namespace motion::eval {

class ProgressReporter {
 public:
  enum class Mode { kAuto, kBar, kJson };
  static Mode parse_mode(const std::string& name);  // auto | bar | json; InvalidArgument otherwise

  ProgressReporter(Mode mode, std::string phase);
  // "progress" events move the bar (or print a line); other events print a JSON line in JSON
  // mode and a log line in bar mode. Every JSON line carries "phase".
  void operator()(const nlohmann::json& event);
  void set_phase(std::string phase) { phase_ = std::move(phase); }
  bool json() const { return json_; }

 private:
  bool json_;
  std::string phase_;
  std::chrono::steady_clock::time_point start_;
  bool bar_open_ = false;
};

}  // namespace motion::eval
