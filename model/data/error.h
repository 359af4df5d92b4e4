#pragma once
// Error types shared by the whole model library. Callers (CLIs, the server) map them to exit
// codes and gRPC status codes; their messages always name what is wrong and where.
#include <stdexcept>
#include <string>

namespace motion {

// A malformed input file: the message names the file, the line and the problem.
struct ParseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A request or config value that is out of range or malformed (maps to INVALID_ARGUMENT).
struct InvalidArgument : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Something named that does not exist: a trial, a model version, a file (maps to NOT_FOUND).
struct NotFound : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace motion
