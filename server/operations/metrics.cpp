#include "server/operations/metrics.h"

namespace motion::server {
namespace {

using prometheus::BuildCounter;
using prometheus::BuildGauge;
using prometheus::BuildHistogram;
using prometheus::Histogram;

// Around the frame periods that matter: 1/240 .. 1/30 s, plus the tails.
const Histogram::BucketBoundaries kSecondsBuckets = {
    0.0001, 0.00025, 0.0005, 0.001, 0.002, 1.0 / 240, 1.0 / 120, 1.0 / 90, 1.0 / 60,
    1.0 / 45, 1.0 / 30, 0.05, 0.1, 0.25, 0.5, 1};
const Histogram::BucketBoundaries kBatchBuckets = {1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024};

prometheus::Histogram& histogram(prometheus::Registry& r, const std::string& name,
                                 const std::string& help,
                                 const Histogram::BucketBoundaries& buckets) {
  return BuildHistogram().Name(name).Help(help).Register(r).Add({}, buckets);
}

}  // namespace

Metrics::Metrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      sessions_active(BuildGauge()
                          .Name("motion_sessions_active")
                          .Help("Stream sessions currently open")
                          .Register(*registry_)
                          .Add({})),
      frames_generated(BuildCounter()
                           .Name("motion_frames_generated_total")
                           .Help("Frames produced by the generator (streams and Generate)")
                           .Register(*registry_)
                           .Add({})),
      frames_dropped(BuildCounter()
                         .Name("motion_frames_dropped_total")
                         .Help("Paced frames dropped because the stream's previous frame was "
                               "still being written (slow reader)")
                         .Register(*registry_)
                         .Add({})),
      generate_sequences(BuildCounter()
                             .Name("motion_generate_sequences_total")
                             .Help("Sequences completed by Generate")
                             .Register(*registry_)
                             .Add({})),
      step_seconds(histogram(*registry_, "motion_step_duration_seconds",
                             "Wall time of one batched generator step", kSecondsBuckets)),
      batch_size(histogram(*registry_, "motion_batch_size", "Sessions per batched step",
                           kBatchBuckets)),
      queue_delay_seconds(histogram(*registry_, "motion_queue_delay_seconds",
                                    "Time from a frame being due to its batch starting",
                                    kSecondsBuckets)),
      frame_lateness_seconds(histogram(*registry_, "motion_frame_lateness_seconds",
                                       "Paced frames: time from due to handed to the transport",
                                       kSecondsBuckets)),
      control_latency_seconds(histogram(*registry_, "motion_control_latency_seconds",
                                        "Control commands: time from received to the first frame made "
                                        "with it handed to the transport",
                                        kSecondsBuckets)),
      started_(BuildCounter()
                   .Name("motion_sessions_started_total")
                   .Help("Stream sessions opened")
                   .Register(*registry_)),
      ended_(BuildCounter()
                 .Name("motion_sessions_ended_total")
                 .Help("Stream sessions ended, by reason")
                 .Register(*registry_)),
      rpcs_(BuildCounter()
                .Name("motion_rpcs_total")
                .Help("Finished RPCs by method and status code")
                .Register(*registry_)),
      model_info_(BuildGauge()
                      .Name("motion_model_info")
                      .Help("1 for each loaded model version; labels: version, variant, active")
                      .Register(*registry_)) {
  started_.Add({});
}

void Metrics::session_started() { started_.Add({}).Increment(); }

void Metrics::session_ended(const std::string& reason) {
  ended_.Add({{"reason", reason}}).Increment();
}

void Metrics::rpc_finished(const std::string& method, const std::string& code) {
  rpcs_.Add({{"method", method}, {"code", code}}).Increment();
}

void Metrics::model_loaded(const std::string& version, const std::string& variant) {
  std::lock_guard<std::mutex> lock(mu_);
  variants_[version] = variant;
  refresh_model_info_locked();
}

void Metrics::model_unloaded(const std::string& version) {
  std::lock_guard<std::mutex> lock(mu_);
  variants_.erase(version);
  refresh_model_info_locked();
}

void Metrics::model_activated(const std::string& version) {
  std::lock_guard<std::mutex> lock(mu_);
  active_ = version;
  refresh_model_info_locked();
}

void Metrics::refresh_model_info_locked() {
  for (auto& [version, gauge] : info_gauges_) model_info_.Remove(gauge);
  info_gauges_.clear();
  for (const auto& [version, variant] : variants_) {
    auto& g = model_info_.Add({{"version", version},
                               {"variant", variant},
                               {"active", version == active_ ? "true" : "false"}});
    g.Set(1);
    info_gauges_[version] = &g;
  }
}

}  // namespace motion::server
