#include "server/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <spdlog/spdlog.h>

#include <fstream>
#include <sstream>

#include "model/data/error.h"
#include "server/transport/group_call.h"
#include "server/transport/rpc_metrics.h"
#include "server/transport/tcp_cork.h"

namespace motion::server {
namespace {

std::string read_file(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument(std::string(what) + ": cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

MotionServer::MotionServer(ServerConfig config)
    : config_(std::move(config)),
      registry_(config_.models_root, config_.max_batch, std::min(config_.max_batch, 16), &metrics_),
      scheduler_(config_.inference_threads, config_.max_batch, config_.max_queue_delay_ms, &metrics_,
                 [] {
                   send_group_steps();
                   release_step();
                 }),
      sessions_(static_cast<size_t>(config_.max_sessions), config_.idle_timeout_seconds),
      admin_(config_.admin_token_file, "admin_token_file", TokenAuth::WithoutToken::kLoopbackOnly),
      streaming_auth_(config_.stream_token_file, "stream_token_file", TokenAuth::WithoutToken::kOpen),
      jobs_(config_.state_dir.empty()
                ? nullptr
                : std::make_unique<JobManager>(config_, *metrics_.registry(),
                                               [this](const std::string& version) {
                                                 registry_.activate(version);
                                               })),
      runtime_{config_,   metrics_, registry_,       scheduler_,
               sessions_, admin_,   streaming_auth_, jobs_.get()},
      motion_service_(runtime_),
      models_service_(runtime_),
      jobs_service_(jobs_.get(), admin_) {}

MotionServer::~MotionServer() { shutdown(std::chrono::duration<double>(0)); }

void MotionServer::start() {
  listen();
  serve();
}

void MotionServer::listen() {
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
  if (!config_.tls_cert.empty()) {
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({read_file(config_.tls_key, "tls_key"),
                                      read_file(config_.tls_cert, "tls_cert")});
    creds = grpc::SslServerCredentials(ssl);
  }
  builder.AddListeningPort(config_.listen, creds, &port_);
  builder.RegisterService(&health_);
  builder.RegisterService(&motion_service_);
  builder.RegisterService(&models_service_);
  builder.RegisterService(&jobs_service_);
  if (config_.grpc_threads > 0) {
    grpc::ResourceQuota quota("motion-server");
    quota.SetMaxThreads(config_.grpc_threads);
    builder.SetResourceQuota(quota);
  }
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<RpcMetricsFactory>(metrics_));
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  server_ = builder.BuildAndStart();
  if (!server_ || port_ == 0)
    throw InvalidArgument("listen: cannot listen on '" + config_.listen + "'");
  spdlog::info("listening on {} (port {}), health NOT_SERVING until the model is ready",
               config_.listen, port_);
  if (!admin_.has_token())
    spdlog::warn("no admin_token_file: admin RPCs (Jobs, Models.Activate) are open to any "
                 "loopback client and refused to all others");
  if (!config_.metrics.empty()) {
    endpoint_ = std::make_unique<MetricsEndpoint>(config_.metrics, metrics_.collectables());
    spdlog::info("metrics on http://{}/metrics (port {})", config_.metrics, endpoint_->port());
  }
}

void MotionServer::serve() {
  registry_.activate(config_.default_model);
  runtime_.accepting = true;
  health_.set_serving(true);
  spdlog::info("serving model {}", config_.default_model);
}

void MotionServer::shutdown(std::chrono::duration<double> deadline) {
  std::lock_guard<std::mutex> lock(shutdown_mu_);
  if (shut_down_) return;
  shut_down_ = true;
  health_.shutdown();  // NOT_SERVING first, so load balancers drain us
  runtime_.accepting = false;
  const auto streams = sessions_.all();
  spdlog::info("shutting down: {} live streams, deadline {:.1f} s", streams.size(), deadline.count());
  for (const auto& call : streams) call->shutdown();
  if (jobs_) jobs_->shutdown();  // first, so that watches of running jobs end with them
  if (server_)
    server_->Shutdown(std::chrono::system_clock::now() +
                      std::chrono::duration_cast<std::chrono::system_clock::duration>(deadline));
  scheduler_.stop();
  endpoint_.reset();
  spdlog::info("shutdown complete");
}

void MotionServer::wait() {
  if (server_) server_->Wait();
}

}  // namespace motion::server
