#include "server/operations/config.h"

#include <CLI/CLI.hpp>
#include <cmath>
#include <set>
#include <toml++/toml.h>

#include "model/data/error.h"

namespace motion::server {
namespace {

template <typename T>
void read(const toml::table& table, const std::string& file, const char* key, T& out) {
  const toml::node* node = table.get(key);
  if (!node) return;
  if constexpr (std::is_same_v<T, std::string>) {
    auto v = node->value<std::string>();
    if (!v) throw InvalidArgument(file + ": " + key + " must be a string");
    out = *v;
  } else if constexpr (std::is_floating_point_v<T>) {
    auto v = node->value<double>();  // accepts integers too
    if (!v) throw InvalidArgument(file + ": " + key + " must be a number");
    out = *v;
  } else {
    auto v = node->value<int64_t>();
    if (!v || (node->is_floating_point()))
      throw InvalidArgument(file + ": " + key + " must be an integer");
    if (*v < std::numeric_limits<T>::min() || *v > std::numeric_limits<T>::max())
      throw InvalidArgument(file + ": " + key + " is out of range");
    out = static_cast<T>(*v);
  }
}

}  // namespace

void load_config_file(const std::string& path, ServerConfig& c) {
  toml::table table;
  try {
    table = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw InvalidArgument(path + ":" + std::to_string(where.line) + ":" +
                          std::to_string(where.column) + ": " + std::string(e.description()));
  }
  static const std::set<std::string> known = {
      "listen", "metrics", "models_root", "default_model", "max_sessions",
      "max_frames_per_session", "max_generate_frames", "max_fps", "max_batch",
      "max_queue_delay_ms", "inference_threads", "grpc_threads", "idle_timeout_seconds",
      "shutdown_deadline_seconds", "tls_cert", "tls_key", "log_level", "admin_token_file", "stream_token_file",
      "state_dir", "data_root", "configs_dir", "bars_file", "motion_train", "motion_eval", "max_running_jobs",
      "max_queued_jobs", "job_threads", "job_nice", "job_cancel_grace_seconds"};
  for (const auto& [key, value] : table)
    if (!known.count(std::string(key.str())))
      throw InvalidArgument(path + ": unknown setting '" + std::string(key.str()) + "'");
  read(table, path, "listen", c.listen);
  read(table, path, "metrics", c.metrics);
  read(table, path, "models_root", c.models_root);
  read(table, path, "default_model", c.default_model);
  read(table, path, "max_sessions", c.max_sessions);
  read(table, path, "max_frames_per_session", c.max_frames_per_session);
  read(table, path, "max_generate_frames", c.max_generate_frames);
  read(table, path, "max_fps", c.max_fps);
  read(table, path, "max_batch", c.max_batch);
  read(table, path, "max_queue_delay_ms", c.max_queue_delay_ms);
  read(table, path, "inference_threads", c.inference_threads);
  read(table, path, "grpc_threads", c.grpc_threads);
  read(table, path, "idle_timeout_seconds", c.idle_timeout_seconds);
  read(table, path, "shutdown_deadline_seconds", c.shutdown_deadline_seconds);
  read(table, path, "tls_cert", c.tls_cert);
  read(table, path, "tls_key", c.tls_key);
  read(table, path, "log_level", c.log_level);
  read(table, path, "admin_token_file", c.admin_token_file);
  read(table, path, "stream_token_file", c.stream_token_file);
  read(table, path, "state_dir", c.state_dir);
  read(table, path, "data_root", c.data_root);
  read(table, path, "configs_dir", c.configs_dir);
  read(table, path, "bars_file", c.bars_file);
  read(table, path, "motion_train", c.motion_train);
  read(table, path, "motion_eval", c.motion_eval);
  read(table, path, "max_running_jobs", c.max_running_jobs);
  read(table, path, "max_queued_jobs", c.max_queued_jobs);
  read(table, path, "job_threads", c.job_threads);
  read(table, path, "job_nice", c.job_nice);
  read(table, path, "job_cancel_grace_seconds", c.job_cancel_grace_seconds);
}

void validate(const ServerConfig& c) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw InvalidArgument("config: " + what);
  };
  require(!c.listen.empty(), "listen must be HOST:PORT");
  require(!c.models_root.empty(), "models_root must be set");
  require(!c.default_model.empty(), "default_model must be set");
  require(c.max_sessions >= 1, "max_sessions must be >= 1");
  require(c.max_frames_per_session >= 0, "max_frames_per_session must be >= 0");
  require(c.max_generate_frames >= 1, "max_generate_frames must be >= 1");
  require(std::isfinite(c.max_fps) && c.max_fps > 0 && c.max_fps <= 10000,
          "max_fps must be in (0, 10000]");
  require(c.max_batch >= 1 && c.max_batch <= 65536, "max_batch must be in [1, 65536]");
  require(std::isfinite(c.max_queue_delay_ms) && c.max_queue_delay_ms >= 0 &&
              c.max_queue_delay_ms <= 1000,
          "max_queue_delay_ms must be in [0, 1000]");
  require(c.inference_threads >= 1 && c.inference_threads <= 256,
          "inference_threads must be in [1, 256]");
  require(c.grpc_threads >= 0 && c.grpc_threads <= 1024, "grpc_threads must be in [0, 1024]");
  require(std::isfinite(c.idle_timeout_seconds) && c.idle_timeout_seconds > 0,
          "idle_timeout_seconds must be > 0");
  require(std::isfinite(c.shutdown_deadline_seconds) && c.shutdown_deadline_seconds >= 0,
          "shutdown_deadline_seconds must be >= 0");
  require(c.tls_cert.empty() == c.tls_key.empty(), "tls_cert and tls_key go together");
  require(c.max_running_jobs >= 1 && c.max_running_jobs <= 64,
          "max_running_jobs must be in [1, 64]");
  require(c.max_queued_jobs >= 0 && c.max_queued_jobs <= 10000,
          "max_queued_jobs must be in [0, 10000]");
  require(c.job_threads >= 1 && c.job_threads <= 256, "job_threads must be in [1, 256]");
  require(c.job_nice >= 0 && c.job_nice <= 19, "job_nice must be in [0, 19]");
  require(std::isfinite(c.job_cancel_grace_seconds) && c.job_cancel_grace_seconds >= 0,
          "job_cancel_grace_seconds must be >= 0");
  static const std::set<std::string> levels = {"trace", "debug", "info", "warn",
                                               "error", "critical", "off"};
  require(levels.count(c.log_level) > 0, "log_level must be one of trace debug info warn error critical off");
}

ConfigFlags::ConfigFlags(CLI::App& app) : app_(app) {
  app.add_option("--config", config_path_, "TOML config file (flags override it)")
      ->check(CLI::ExistingFile);
  app.add_option("--listen", flags_.listen, "gRPC address HOST:PORT")->capture_default_str();
  app.add_option("--metrics", flags_.metrics, "Prometheus address HOST:PORT (empty: off)")
      ->capture_default_str();
  app.add_option("--models-root", flags_.models_root, "directory of model versions")
      ->capture_default_str();
  app.add_option("--default-model", flags_.default_model, "version active at startup")
      ->capture_default_str();
  app.add_option("--max-sessions", flags_.max_sessions, "concurrent stream cap")
      ->capture_default_str();
  app.add_option("--max-frames-per-session", flags_.max_frames_per_session,
                 "frames cap per session (0: none)")->capture_default_str();
  app.add_option("--max-generate-frames", flags_.max_generate_frames,
                 "cap on count*frames of one Generate")->capture_default_str();
  app.add_option("--max-fps", flags_.max_fps, "highest paced fps")->capture_default_str();
  app.add_option("--max-batch", flags_.max_batch, "sessions per batched step")
      ->capture_default_str();
  app.add_option("--max-queue-delay-ms", flags_.max_queue_delay_ms,
                 "longest a due frame waits for its batch")->capture_default_str();
  app.add_option("--inference-threads", flags_.inference_threads,
                 "step threads: batched forward passes on separate cores")->capture_default_str();
  app.add_option("--grpc-threads", flags_.grpc_threads, "cap on gRPC threads (0: default)")
      ->capture_default_str();
  app.add_option("--idle-timeout", flags_.idle_timeout_seconds,
                 "seconds without progress before a stream is ended")->capture_default_str();
  app.add_option("--shutdown-deadline", flags_.shutdown_deadline_seconds,
                 "seconds in-flight RPCs get on SIGINT/SIGTERM")->capture_default_str();
  app.add_option("--tls-cert", flags_.tls_cert, "PEM certificate chain");
  app.add_option("--tls-key", flags_.tls_key, "PEM private key");
  app.add_option("--log-level", flags_.log_level, "spdlog level")->capture_default_str();
  app.add_option("--admin-token-file", flags_.admin_token_file,
                 "bearer token of admin RPCs (empty: loopback clients only)");
  app.add_option("--stream-token-file", flags_.stream_token_file,
                 "bearer token of Stream and Generate (empty: open)");
  app.add_option("--state-dir", flags_.state_dir, "job records (empty: jobs off)");
  app.add_option("--data-root", flags_.data_root, "datasets training jobs may name");
  app.add_option("--configs-dir", flags_.configs_dir, "base configs training jobs may name")
      ->capture_default_str();
  app.add_option("--bars-file", flags_.bars_file, "bars a training job's activation gates on")
      ->capture_default_str();
  app.add_option("--motion-train", flags_.motion_train, "motion-train binary")
      ->capture_default_str();
  app.add_option("--motion-eval", flags_.motion_eval, "motion-eval binary")->capture_default_str();
  app.add_option("--max-running-jobs", flags_.max_running_jobs, "jobs run at once")
      ->capture_default_str();
  app.add_option("--max-queued-jobs", flags_.max_queued_jobs, "jobs waiting at most")
      ->capture_default_str();
  app.add_option("--job-threads", flags_.job_threads, "cap on a job's threads")
      ->capture_default_str();
  app.add_option("--job-nice", flags_.job_nice, "niceness of job processes")->capture_default_str();
  app.add_option("--job-cancel-grace", flags_.job_cancel_grace_seconds,
                 "seconds from SIGTERM to SIGKILL of a cancelled job")->capture_default_str();
}

ServerConfig ConfigFlags::resolve() const {
  ServerConfig c;
  if (!config_path_.empty()) load_config_file(config_path_, c);
  auto given = [&](const char* flag) { return app_.count(flag) > 0; };
  if (given("--listen")) c.listen = flags_.listen;
  if (given("--metrics")) c.metrics = flags_.metrics;
  if (given("--models-root")) c.models_root = flags_.models_root;
  if (given("--default-model")) c.default_model = flags_.default_model;
  if (given("--max-sessions")) c.max_sessions = flags_.max_sessions;
  if (given("--max-frames-per-session")) c.max_frames_per_session = flags_.max_frames_per_session;
  if (given("--max-generate-frames")) c.max_generate_frames = flags_.max_generate_frames;
  if (given("--max-fps")) c.max_fps = flags_.max_fps;
  if (given("--max-batch")) c.max_batch = flags_.max_batch;
  if (given("--max-queue-delay-ms")) c.max_queue_delay_ms = flags_.max_queue_delay_ms;
  if (given("--inference-threads")) c.inference_threads = flags_.inference_threads;
  if (given("--grpc-threads")) c.grpc_threads = flags_.grpc_threads;
  if (given("--idle-timeout")) c.idle_timeout_seconds = flags_.idle_timeout_seconds;
  if (given("--shutdown-deadline")) c.shutdown_deadline_seconds = flags_.shutdown_deadline_seconds;
  if (given("--tls-cert")) c.tls_cert = flags_.tls_cert;
  if (given("--tls-key")) c.tls_key = flags_.tls_key;
  if (given("--log-level")) c.log_level = flags_.log_level;
  if (given("--admin-token-file")) c.admin_token_file = flags_.admin_token_file;
  if (given("--stream-token-file")) c.stream_token_file = flags_.stream_token_file;
  if (given("--state-dir")) c.state_dir = flags_.state_dir;
  if (given("--data-root")) c.data_root = flags_.data_root;
  if (given("--configs-dir")) c.configs_dir = flags_.configs_dir;
  if (given("--bars-file")) c.bars_file = flags_.bars_file;
  if (given("--motion-train")) c.motion_train = flags_.motion_train;
  if (given("--motion-eval")) c.motion_eval = flags_.motion_eval;
  if (given("--max-running-jobs")) c.max_running_jobs = flags_.max_running_jobs;
  if (given("--max-queued-jobs")) c.max_queued_jobs = flags_.max_queued_jobs;
  if (given("--job-threads")) c.job_threads = flags_.job_threads;
  if (given("--job-nice")) c.job_nice = flags_.job_nice;
  if (given("--job-cancel-grace")) c.job_cancel_grace_seconds = flags_.job_cancel_grace_seconds;
  validate(c);
  return c;
}

}  // namespace motion::server
