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
    : json_(mode == Mode::kJson || (mode == Mode::kAuto && !isatty(fileno(stderr)))),
      phase_(std::move(phase)),
      start_(std::chrono::steady_clock::now()) {}

void ProgressReporter::operator()(const nlohmann::json& event) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (json_) {
    nlohmann::json line = event;
    line["phase"] = phase_;
    line["elapsed_s"] = elapsed;
    std::fprintf(stdout, "%s\n", line.dump().c_str());
    std::fflush(stdout);
    return;
  }
  const std::string kind = event.value("event", "");
  if (kind == "progress" && event.contains("step") && event.contains("total")) {
    const double step = event["step"].get<double>(), total = std::max(1.0, event["total"].get<double>());
    const double frac = std::min(1.0, step / total);
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(frac * kWidth);
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
    std::string extra;
    for (const auto& [key, value] : event.items())
      if (key != "event" && key != "step" && key != "total")
        extra += " " + key + " " + (value.is_number_float() ? fmt_number(value.get<double>()) : value.dump());
    std::fprintf(stderr, "\r%s [%s%s] %3.0f%% %g/%g%s  %.0fs eta %.0fs\033[K", phase_.c_str(),
                 std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(), frac * 100, step,
                 total, extra.c_str(), elapsed, eta);
    bar_open_ = true;
  } else {
    if (bar_open_) std::fputc('\n', stderr);
    bar_open_ = false;
    std::fprintf(stderr, "%s: %s\n", phase_.c_str(), event.dump().c_str());
  }
  std::fflush(stderr);
}

}  // namespace motion::eval
