#include "model/eval/progress_reporter.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "model/data/error.h"

namespace motion::eval {
namespace {
std::string fmt_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}
}  // namespace

ProgressReporter::Mode ProgressReporter::parse_mode(const std::string& name) {
  if (name == "auto") return Mode::kAuto;
  if (name == "bar") return Mode::kBar;
  if (name == "json") return Mode::kJson;
  throw InvalidArgument("--progress must be auto, bar or json, got '" + name + "'");
}

ProgressReporter::ProgressReporter(Mode mode, std::string phase)
    : json_(mode == Mode::kJson || (mode == Mode::kAuto && !isatty(fileno(stdout)))),
      phase_(std::move(phase)),
      start_(std::chrono::steady_clock::now()) {}

void ProgressReporter::operator()(const nlohmann::json& event) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const std::string kind = event.value("event", "");
  const bool is_progress = kind == "progress" && event.contains("step") && event.contains("steps");
  double frac = 0, eta = 0;
  if (is_progress) {
    frac = std::clamp(event["step"].get<double>() / std::max(1.0, event["steps"].get<double>()), 0.0, 1.0);
    eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
  }
  if (json_) {
    nlohmann::json line = event;
    line["phase"] = phase_;
    line["elapsed_s"] = elapsed;
    if (is_progress) line["eta_s"] = eta;
    std::fprintf(stdout, "%s\n", line.dump().c_str());
    std::fflush(stdout);
    return;
  }
  if (is_progress) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(frac * kWidth);
    std::string extra;
    for (const auto& [key, value] : event.items())
      if (key != "event" && key != "step" && key != "steps")
        extra += " " + key + " " + (value.is_number_float() ? fmt_number(value.get<double>()) : value.dump());
    std::fprintf(stdout, "\r%s [%s%s] %s/%s%s ETA %02d:%02d\033[K", phase_.c_str(), std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), event["step"].dump().c_str(),
                 event["steps"].dump().c_str(), extra.c_str(), int(eta) / 60, int(eta) % 60);
    bar_open_ = true;
  } else {
    if (bar_open_) std::fputc('\n', stdout);
    bar_open_ = false;
    std::fprintf(stdout, "%s: %s\n", phase_.c_str(), event.dump().c_str());
  }
  std::fflush(stdout);
}

}  // namespace motion::eval
