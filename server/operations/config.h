#pragma once
// motion-server configuration: defaults, an optional TOML file, then command-line flags.
#include <cstdint>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace motion::server {

struct ServerConfig {
  std::string listen = "127.0.0.1:50051";   // gRPC address (HOST:PORT; port 0 = any free port)
  std::string metrics = "127.0.0.1:9464";   // Prometheus /metrics address; empty = disabled
  std::string models_root = "models";       // one subdirectory per model version
  std::string default_model = "default";    // version active at startup
  int max_sessions = 1000;                  // concurrent Stream sessions (RESOURCE_EXHAUSTED)
  int64_t max_frames_per_session = 0;       // cap on a session's frames; 0 = unbounded
  int64_t max_generate_frames = 1000000;    // cap on count * frames of one Generate
  double max_fps = 240;                     // highest paced fps a session may ask for
  int max_batch = 256;                      // sessions per batched step
  double max_queue_delay_ms = 2;            // longest a due frame waits for its batch to fill
  int inference_threads = 1;                // step loops (threads) of the scheduler, one per core
  int grpc_threads = 0;                     // cap on gRPC's threads; 0 = gRPC's default
  double idle_timeout_seconds = 300;        // end a stream with no progress for this long
  double shutdown_deadline_seconds = 5;     // SIGINT/SIGTERM: in-flight RPCs get this long
  std::string tls_cert;                     // PEM files; both or neither
  std::string tls_key;
  std::string log_level = "info";           // trace debug info warn error critical off
  // Admin RPCs (Jobs, Models.Activate): a file holding the bearer token; empty = only loopback
  // clients may call them.
  std::string admin_token_file;
  std::string stream_token_file;            // Stream and Generate's own token; empty = open
  // Jobs (training, evaluation): off while state_dir is empty.
  std::string state_dir;                    // job records and their working files
  std::string data_root;                    // datasets a training job may name
  std::string configs_dir = "models";       // base configs a training job may name (NAME.toml)
  std::string bars_file = "models/bars.toml";  // what a training job's `activate` gates on
  std::string motion_train = "motion-train";  // the tools' paths (PATH is searched)
  std::string motion_eval = "motion-eval";
  int max_running_jobs = 1;                 // children at once; the rest queue in order
  int max_queued_jobs = 16;                 // queued beyond that: RESOURCE_EXHAUSTED
  int job_threads = 2;                      // cap on a job's intra-op threads
  int job_nice = 10;                        // children's niceness, so streaming keeps its pace
  double job_cancel_grace_seconds = 30;     // SIGTERM -> SIGKILL
};

// Reads a TOML file over `config`; throws InvalidArgument naming the file and key (unknown
// keys included, so a typo is not silently ignored).
void load_config_file(const std::string& path, ServerConfig& config);

// Checks ranges and combinations; throws InvalidArgument naming the setting.
void validate(const ServerConfig& config);

// Registers the flags on `app`; resolve() after app.parse() gives defaults < --config file <
// explicit flags, validated.
class ConfigFlags {
 public:
  explicit ConfigFlags(CLI::App& app);
  ServerConfig resolve() const;

 private:
  CLI::App& app_;
  std::string config_path_;
  ServerConfig flags_;
};

}  // namespace motion::server
