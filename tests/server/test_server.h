#pragma once
// An in-process motion-server on a free port with a real gRPC channel, over a temporary models
// root holding the shipped model twice (versions v1 and v2, symlinks to models/default;
// use_tiny_model() makes v2 a different network).
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "model/runtime/native_generator.h"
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
// wait_for_ready: a failed connection attempt is retried until the deadline instead of failing
// the call (for many concurrent new channels, where one connect may fail transiently).
StreamResult run_stream(const std::shared_ptr<grpc::Channel>& channel, const v1::OpenSession& open,
                        bool wait_for_ready = false);
v1::StreamRequest open_request(const v1::OpenSession& open);
// Opens one session on a StreamGroup call and reads its events until its end, the first read
// `wait` after the open (a reader that falls behind); then half-closes and finishes.
std::vector<v1::GroupEvent> run_group(const std::shared_ptr<grpc::Channel>& channel,
                                      const v1::OpenSession& open,
                                      std::chrono::milliseconds wait = std::chrono::milliseconds(0));

// A live stream whose responses a background thread collects; the test steers it meanwhile.
class LiveStream {
 public:
  // read = false: nothing is read until start_reading (a reader that falls behind).
  LiveStream(const std::shared_ptr<grpc::Channel>& channel, const v1::OpenSession& open,
             bool read = true)
      : stub_(v1::MotionSynthesis::NewStub(channel)), stream_(stub_->Stream(&ctx_)) {
    stream_->Write(open_request(open));
    if (read) start_reading();
  }
  void start_reading() {
    reader_ = std::thread([this] {
      v1::StreamResponse msg;
      while (stream_->Read(&msg)) {
        std::lock_guard<std::mutex> lock(mu_);
        if (msg.has_header()) header_ = msg.header();
        if (msg.has_frame()) frames_.push_back(msg.frame());
        if (msg.has_end()) end_ = msg.end();
        if (msg.has_error()) errors_.push_back(msg.error());
        cv_.notify_all();
      }
    });
  }
  ~LiveStream() {
    if (reader_.joinable()) {
      ctx_.TryCancel();
      reader_.join();
    }
  }
  void send(const v1::StreamRequest& r) { stream_->Write(r); }
  size_t frames() {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_.size();
  }
  // Hang guards of 60 s: both wait on frames the server sends.
  bool wait_frames(size_t n) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(60), [&] { return frames_.size() >= n; });
  }
  // Until a frame with index >= `index` has arrived (dropped frames leave gaps in the indices).
  bool wait_index(int64_t index) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(60),
                        [&] { return !frames_.empty() && frames_.back().index() >= index; });
  }
  int64_t last_index() {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_.empty() ? -1 : frames_.back().index();
  }
  std::vector<v1::Frame> copy() {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_;
  }
  std::vector<v1::CommandError> errors() {  // refused set_control commands
    std::lock_guard<std::mutex> lock(mu_);
    return errors_;
  }
  v1::SessionHeader header() {
    std::lock_guard<std::mutex> lock(mu_);
    return header_;
  }
  grpc::Status finish(v1::SessionEnd* end) {
    stream_->WritesDone();
    reader_.join();
    if (end) *end = end_;
    return stream_->Finish();
  }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<v1::MotionSynthesis::Stub> stub_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>> stream_;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  v1::SessionHeader header_;
  std::vector<v1::Frame> frames_;
  v1::SessionEnd end_;
  std::vector<v1::CommandError> errors_;
};

// Sends `requests`, reads everything, returns the final status.
grpc::Status stream_status(const std::shared_ptr<grpc::Channel>& channel,
                           const std::vector<v1::StreamRequest>& requests);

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
// The same from a given state.
std::vector<std::vector<float>> direct_frames(const Generator& generator, SessionState state,
                                              int frames);
// Largest |a - b| over the frame's values; infinity on a size mismatch.
double max_abs_diff(const v1::Frame& frame, const std::vector<float>& expected);

// Polls `condition` every 10 ms for up to `seconds`: a hang guard, never a timing claim.
bool eventually(const std::function<bool()>& condition, double seconds = 60);

// Replaces version `dir` (a symlink to the shipped model) with a tiny model motion-train
// trains from scratch in a few seconds: same skeleton, different weights. `extra`: more
// motion-train flags ("--control true": a steerable model).
void use_tiny_model(const std::filesystem::path& dir, const std::string& extra = "");

// GET `path` from 127.0.0.1:`port` over HTTP/1.0; the whole response, "" if nothing listens.
std::string http_get(int port, const std::string& path);
// The value of the first Prometheus sample line that starts with `series` (name plus labels).
double sample(const std::string& text, const std::string& series);
// A histogram's _sum and _count from one real scrape of the server's /metrics; the mean over a
// period is the difference of two scrapes' sums over that of their counts.
struct HistogramTotals {
  double sum = 0, count = 0;
};
HistogramTotals scrape_histogram(int metrics_port, const std::string& name);
// A channel of its own to `t` with a small HTTP/2 receive window (no BDP probing, 16 KB of
// lookahead), so a client that stops reading holds little beyond what the server still queues.
std::shared_ptr<grpc::Channel> small_window_channel(const TestServer& t);
double mean_between(const HistogramTotals& before, const HistogramTotals& after);

}  // namespace motion::test
