#pragma once
// Channel set-up and error formatting shared by motionctl and motion-bench.
#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

namespace motion::client {

struct ConnectionOptions {
  std::string server = "localhost:50051";
  bool tls = false;
  std::string ca_cert;      // PEM file of the root certificates; empty = system roots
  std::string tls_override;  // expected server name in the certificate (tests, IP addresses)
  std::string lb_policy;     // "round_robin" etc.; empty = gRPC's default (pick_first)
};

// A channel to `options.server` that accepts large Generate messages. Throws std::runtime_error
// when a certificate file cannot be read.
std::shared_ptr<grpc::Channel> make_channel(const ConnectionOptions& options);

// "NOT_FOUND: open.model_version: ..." for humans.
std::string describe(const grpc::Status& status);

// 0 OK; 2 bad request (INVALID_ARGUMENT, NOT_FOUND, ALREADY_EXISTS, FAILED_PRECONDITION); 3
// server refused
// (RESOURCE_EXHAUSTED, UNAVAILABLE, DEADLINE_EXCEEDED); 1 anything else.
int exit_code(const grpc::Status& status);

}  // namespace motion::client
