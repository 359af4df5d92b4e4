#pragma once
// An in-process motion-server on a free port with a real gRPC channel, over a temporary models
// root holding the shipped model twice (versions v1 and v2, symlinks to models/default;
// use_tiny_model() makes v2 a different network).
#include <grpcpp/grpcpp.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "model/generate/generator.h"
#include "motion/v1/models.grpc.pb.h"
#include "motion/v1/motion.grpc.pb.h"
#include "server/server.h"

namespace motion::test {

std::string default_model_dir();

class TestServer {
 public:
  // `tweak` edits the config before the server starts; start = false leaves it unstarted.
  explicit TestServer(const std::function<void(server::ServerConfig&)>& tweak = {},
                      bool start = true);
  ~TestServer();
  server::MotionServer& server() { return *server_; }
  std::shared_ptr<grpc::Channel> channel();
  std::string address() const;
  int metrics_port() const { return server_->metrics_port(); }
  const std::filesystem::path& root() const { return root_; }
  server::ServerConfig config;

 private:
  std::filesystem::path root_;
  std::unique_ptr<server::MotionServer> server_;
};

struct StreamResult {
  v1::SessionHeader header;
  std::vector<v1::Frame> frames;
  v1::SessionEnd end;
  grpc::Status status;
};

// Opens a session, reads until the server ends it, half-closes and finishes.
StreamResult run_stream(const std::shared_ptr<grpc::Channel>& channel, const v1::OpenSession& open);
// Sends `requests`, reads everything, returns the final status.
grpc::Status stream_status(const std::shared_ptr<grpc::Channel>& channel,
                           const std::vector<v1::StreamRequest>& requests);
v1::StreamRequest open_request(const v1::OpenSession& open);

// The style a header reports, as the generator's enum.
inline StyleMode from_proto(v1::StyleMode s) {
  return s == v1::STYLE_MODE_ONES ? StyleMode::kOnes : StyleMode::kCurrent;
}

// Server frames against a direct run of the same checkpoint, channels format (degrees and file
// units): batched float products differ from a batch of one only in rounding (8.8e-5 measured
// over 50 concurrent sessions; the margin covers the integrated root position of long streams).
constexpr double kChannelTolerance = 1e-2;

// What the generator gives for these settings run alone: frame 0 = output(start), then steps.
std::vector<std::vector<float>> direct_frames(const Generator& generator, const Seed& seed,
                                              uint64_t rng_seed, float noise, StyleMode style,
                                              OutputFormat format, int frames);
// Largest |a - b| over the frame's values; infinity on a size mismatch.
double max_abs_diff(const v1::Frame& frame, const std::vector<float>& expected);

// Polls `condition` every 10 ms for up to `seconds`: a hang guard, never a timing claim.
bool eventually(const std::function<bool()>& condition, double seconds = 60);

// Replaces version `dir` (a symlink to the shipped model) with a tiny model motion-train
// trains from scratch in a few seconds: same skeleton, different weights.
void use_tiny_model(const std::filesystem::path& dir);

// GET `path` from 127.0.0.1:`port` over HTTP/1.0; the whole response, "" if nothing listens.
std::string http_get(int port, const std::string& path);
// The value of the first Prometheus sample line that starts with `series` (name plus labels).
double sample(const std::string& text, const std::string& series);

}  // namespace motion::test
