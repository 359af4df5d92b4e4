#pragma once
// The server's own error kinds, beside the library's (InvalidArgument, NotFound, ParseError in
// model/data/error.h). Plain exceptions, so code without gRPC can throw them; the transport maps
// each to its status code (status.h).
#include <stdexcept>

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

}  // namespace motion::server
