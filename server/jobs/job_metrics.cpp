#include "server/jobs/job_metrics.h"

#include <algorithm>
#include <cctype>
#include <map>

namespace motion::server {
namespace {

using prometheus::BuildCounter;
using prometheus::BuildGauge;
using prometheus::BuildHistogram;

// Ten seconds (a smoke run) to two days.
const prometheus::Histogram::BucketBoundaries kJobSecondsBuckets = {
    10, 30, 60, 300, 900, 1800, 3600, 7200, 14400, 28800, 86400, 172800};

const v1::JobKind kKinds[] = {v1::JOB_KIND_TRAINING, v1::JOB_KIND_EVALUATION};
const v1::JobState kStates[] = {v1::JOB_STATE_QUEUED,    v1::JOB_STATE_RUNNING,
                                v1::JOB_STATE_SUCCEEDED, v1::JOB_STATE_FAILED,
                                v1::JOB_STATE_CANCELLED, v1::JOB_STATE_INTERRUPTED};

std::string lower_suffix(const std::string& name, const std::string& prefix) {
  std::string s = name.substr(prefix.size());
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

std::string kind_name(v1::JobKind kind) {
  return lower_suffix(v1::JobKind_Name(kind), "JOB_KIND_");
}
std::string state_name(v1::JobState state) {
  return lower_suffix(v1::JobState_Name(state), "JOB_STATE_");
}

JobMetrics::JobMetrics(prometheus::Registry& r)
    : jobs_(BuildGauge().Name("motion_jobs").Help("Jobs by kind and state").Register(r)),
      starts_(BuildCounter()
                  .Name("motion_job_starts_total")
                  .Help("Job child processes started (first runs and resumes)")
                  .Register(r)),
      ends_(BuildCounter()
                .Name("motion_job_ends_total")
                .Help("Job runs ended, by result (succeeded, failed, cancelled, interrupted)")
                .Register(r)),
      duration_(BuildHistogram()
                    .Name("motion_job_duration_seconds")
                    .Help("Wall time of one job run, start to end")
                    .Register(r)),
      progress_(BuildGauge()
                    .Name("motion_job_progress_ratio")
                    .Help("Mean fraction of steps done over the running jobs of a kind")
                    .Register(r)) {
  for (auto kind : kKinds) {
    for (auto state : kStates) jobs_.Add({{"kind", kind_name(kind)}, {"state", state_name(state)}});
    progress_.Add({{"kind", kind_name(kind)}});
  }
}

void JobMetrics::refresh(const std::vector<const v1::Job*>& jobs) {
  std::map<std::pair<v1::JobKind, v1::JobState>, int> counts;
  std::map<v1::JobKind, std::pair<double, int>> progress;
  for (const v1::Job* j : jobs) {
    ++counts[{j->kind(), j->state()}];
    if (j->state() == v1::JOB_STATE_RUNNING) {
      auto& [sum, n] = progress[j->kind()];
      if (j->progress().steps() > 0)
        sum += static_cast<double>(j->progress().step()) / static_cast<double>(j->progress().steps());
      ++n;
    }
  }
  for (auto kind : kKinds) {
    for (auto state : kStates)
      jobs_.Add({{"kind", kind_name(kind)}, {"state", state_name(state)}})
          .Set(counts[{kind, state}]);
    const auto [sum, n] = progress[kind];
    progress_.Add({{"kind", kind_name(kind)}}).Set(n > 0 ? sum / n : 0);
  }
}

void JobMetrics::started(v1::JobKind kind) { starts_.Add({{"kind", kind_name(kind)}}).Increment(); }

void JobMetrics::ended(const v1::Job& job, double seconds) {
  ends_.Add({{"kind", kind_name(job.kind())}, {"result", state_name(job.state())}}).Increment();
  duration_.Add({{"kind", kind_name(job.kind())}}, kJobSecondsBuckets).Observe(seconds);
}

}  // namespace motion::server
