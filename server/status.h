#pragma once
// Server-side error types and their mapping to gRPC status codes. Library errors
// (InvalidArgument, NotFound, ParseError) come from model/data/error.h.
#include <grpcpp/support/status.h>

#include <stdexcept>
#include <string>

namespace motion::server {

struct ResourceExhausted : std::runtime_error {
  using std::runtime_error::runtime_error;
};
struct FailedPrecondition : std::runtime_error {
  using std::runtime_error::runtime_error;
};
struct AlreadyExists : std::runtime_error {
  using std::runtime_error::runtime_error;
};
struct Unavailable : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The status for the exception being handled (call inside a catch block).
grpc::Status current_exception_status();

// "INVALID_ARGUMENT", ... for metrics labels and logs.
const char* status_code_name(grpc::StatusCode code);

}  // namespace motion::server
