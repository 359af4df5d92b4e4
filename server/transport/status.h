#pragma once
// The mapping of errors to gRPC status codes: the library's (model/data/error.h) and the
// server's own (errors.h).
#include <grpcpp/support/status.h>

#include <string>

#include "server/engine/errors.h"

namespace motion::server {

// The status for the exception being handled (call inside a catch block).
grpc::Status current_exception_status();

// "INVALID_ARGUMENT", ... for metrics labels and logs.
const char* status_code_name(grpc::StatusCode code);

}  // namespace motion::server
