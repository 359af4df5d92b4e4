#pragma once
// Who may call the admin RPCs (Jobs, Models.Activate): with a token file configured, callers
// sending `authorization: Bearer <token>`; without one, loopback clients only.
#include <grpcpp/grpcpp.h>

#include <string>

namespace motion::server {

class AdminAuth {
 public:
  // Reads the token (surrounding whitespace trimmed) from `token_file`; "" = no token. Throws
  // InvalidArgument when the file cannot be read or holds no token.
  explicit AdminAuth(const std::string& token_file);
  bool has_token() const { return !token_.empty(); }
  // OK; UNAUTHENTICATED without a bearer token; PERMISSION_DENIED with a wrong one, or from a
  // non-loopback peer when no token is configured. The token is never logged.
  grpc::Status check(const grpc::ServerContextBase& ctx) const;

 private:
  std::string token_;
};

// Equal strings in time that depends only on their lengths.
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace motion::server
