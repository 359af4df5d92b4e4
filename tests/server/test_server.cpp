#include "tests/server/test_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <thread>

#include "tests/run_tool.h"

namespace fs = std::filesystem;

namespace motion::test {

std::string default_model_dir() { return std::string(MOTION_SOURCE_DIR) + "/models/default"; }

TestServer::TestServer(const std::function<void(server::ServerConfig&)>& tweak, bool start) {
  std::mt19937_64 rng(std::random_device{}());
  root_ = fs::temp_directory_path() / ("motion-server-test-" + std::to_string(rng()));
  fs::create_directories(root_);
  fs::create_directory_symlink(default_model_dir(), root_ / "v1");
  fs::create_directory_symlink(default_model_dir(), root_ / "v2");
  config.listen = "127.0.0.1:0";
  config.metrics = "127.0.0.1:0";
  config.models_root = root_.string();
  config.default_model = "v1";
  config.inference_threads = 1;
  config.max_sessions = 100;
  config.max_frames_per_session = 100000;
  config.max_generate_frames = 5000;
  if (tweak) tweak(config);
  server_ = std::make_unique<server::MotionServer>(config);
  if (start) server_->start();
}

TestServer::~TestServer() {
  server_.reset();
  std::error_code ec;
  fs::remove_all(root_, ec);
}

std::string TestServer::address() const { return "127.0.0.1:" + std::to_string(server_->port()); }

std::shared_ptr<grpc::Channel> TestServer::channel() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(std::numeric_limits<int>::max());
  // A channel of its own per caller, so concurrent streams do not share one HTTP/2 connection.
  args.SetInt("test.unique", static_cast<int>(std::random_device{}() & 0x7fffffff));
  return grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), args);
}

v1::StreamRequest open_request(const v1::OpenSession& open) {
  v1::StreamRequest r;
  *r.mutable_open() = open;
  return r;
}

StreamResult run_stream(const std::shared_ptr<grpc::Channel>& channel, const v1::OpenSession& open,
                        bool wait_for_ready) {
  StreamResult result;
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  ctx.set_wait_for_ready(wait_for_ready);
  auto stream = stub->Stream(&ctx);
  stream->Write(open_request(open));
  v1::StreamResponse msg;
  while (stream->Read(&msg)) {
    if (msg.has_header()) result.header = msg.header();
    if (msg.has_frame()) result.frames.push_back(msg.frame());
    if (msg.has_end()) {
      result.end = msg.end();
      stream->WritesDone();
    }
  }
  result.status = stream->Finish();
  return result;
}

std::vector<v1::GroupEvent> run_group(const std::shared_ptr<grpc::Channel>& channel,
                                      const v1::OpenSession& open,
                                      std::chrono::milliseconds wait) {
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto stream = stub->StreamGroup(&ctx);
  v1::GroupRequest req;
  auto* c = req.add_commands();
  c->set_key(3);
  *c->mutable_command()->mutable_open() = open;
  stream->Write(req);
  std::this_thread::sleep_for(wait);
  std::vector<v1::GroupEvent> events;
  v1::GroupResponse msg;
  bool ended = false;
  while (!ended && stream->Read(&msg))
    for (const auto& e : msg.events()) {
      events.push_back(e);
      ended = ended || e.has_end() || e.has_error();
    }
  stream->WritesDone();
  while (stream->Read(&msg)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
  return events;
}

grpc::Status stream_status(const std::shared_ptr<grpc::Channel>& channel,
                           const std::vector<v1::StreamRequest>& requests) {
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto stream = stub->Stream(&ctx);
  for (const auto& r : requests) stream->Write(r);
  stream->WritesDone();
  v1::StreamResponse msg;
  while (stream->Read(&msg)) {
  }
  return stream->Finish();
}

std::vector<std::vector<float>> direct_frames(const Generator& generator, const Seed& seed,
                                              uint64_t rng_seed, float noise, StyleMode style,
                                              OutputFormat format, int frames) {
  return direct_frames(generator, generator.start(seed, rng_seed, noise, style, format), frames);
}

std::vector<std::vector<float>> direct_frames(const Generator& generator, SessionState state,
                                              int frames) {
  std::vector<std::vector<float>> out{generator.output(state)};
  std::vector<std::vector<float>> step;
  for (int i = 1; i < frames; ++i) {
    generator.step({&state}, step);
    out.push_back(step.at(0));
  }
  return out;
}

double max_abs_diff(const v1::Frame& frame, const std::vector<float>& expected) {
  if (static_cast<size_t>(frame.values_size()) != expected.size())
    return std::numeric_limits<double>::infinity();
  double worst = 0;
  for (size_t i = 0; i < expected.size(); ++i)
    worst = std::max(worst, std::abs(static_cast<double>(frame.values(static_cast<int>(i))) - expected[i]));
  return worst;
}

bool eventually(const std::function<bool()>& condition, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return condition();
}

void use_tiny_model(const fs::path& dir, const std::string& extra) {
  fs::remove(dir);
  std::string out;
  const std::string args = "--out " + dir.string() + " --data " MOTION_DATA_DIR "/cmu" +
                           " --latent 8 --steps 2 --batch 4 --threads 1 --val-every 0" +
                           " --checkpoint-every 0 --progress json " + extra;
  ASSERT_EQ(run_tool(MOTION_BINARY_DIR "/model/tools/motion-train", args, out), 0) << out;
}

std::string http_get(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return "";
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
  (void)!write(fd, req.data(), req.size());
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = read(fd, buf, sizeof buf)) > 0;) out.append(buf, static_cast<size_t>(n));
  close(fd);
  return out;
}

double sample(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(series, 0) == 0 && line.size() > series.size() &&
        (line[series.size()] == ' ' || line[series.size()] == '{'))
      return std::stod(line.substr(line.rfind(' ') + 1));
  ADD_FAILURE() << "no series " << series;
  return -1;
}

HistogramTotals scrape_histogram(int metrics_port, const std::string& name) {
  const std::string text = http_get(metrics_port, "/metrics");
  return {sample(text, name + "_sum"), sample(text, name + "_count")};
}

std::shared_ptr<grpc::Channel> small_window_channel(const TestServer& t) {
  grpc::ChannelArguments args;
  args.SetInt("grpc.http2.bdp_probe", 0);
  args.SetInt("grpc.http2.lookahead_bytes", 16384);
  args.SetInt("test.unique", static_cast<int>(std::random_device{}() & 0x7fffffff));  // not a shared subchannel
  return grpc::CreateCustomChannel(t.address(), grpc::InsecureChannelCredentials(), args);
}

double mean_between(const HistogramTotals& before, const HistogramTotals& after) {
  const double count = after.count - before.count;
  return count > 0 ? (after.sum - before.sum) / count : 0;
}

}  // namespace motion::test
