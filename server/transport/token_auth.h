#pragma once
// Bearer-token checks of incoming calls: `authorization: Bearer <token>` metadata against a token
// read from a file. The admin RPCs (Jobs, Models.Activate) use one; streaming (Stream, Generate)
// may have its own.
#include <grpcpp/grpcpp.h>

#include <string>

namespace motion::server {

class TokenAuth {
 public:
  // What a call without a configured token gets: admin RPCs are served to loopback clients
  // only, streaming to everyone.
  enum class WithoutToken { kLoopbackOnly, kOpen };
  // Reads the token (surrounding whitespace trimmed) from `token_file`; "" = no token. Throws
  // InvalidArgument naming `setting` when the file cannot be read or holds no token.
  TokenAuth(const std::string& token_file, const std::string& setting, WithoutToken without);
  bool has_token() const { return !token_.empty(); }
  // OK; UNAUTHENTICATED without a bearer token; PERMISSION_DENIED with a wrong one, or from a
  // non-loopback peer when there is no token and kLoopbackOnly. The token is never logged.
  grpc::Status check(const grpc::ServerContextBase& ctx) const;

 private:
  std::string token_;
  std::string setting_;
  WithoutToken without_;
};

// Equal strings in time that depends only on their lengths.
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace motion::server
