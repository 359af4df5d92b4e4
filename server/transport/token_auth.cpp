#include "server/transport/token_auth.h"

#include <fstream>
#include <sstream>

#include "model/data/error.h"

namespace motion::server {

TokenAuth::TokenAuth(const std::string& token_file, const std::string& setting,
                     WithoutToken without)
    : setting_(setting), without_(without) {
  if (token_file.empty()) return;
  std::ifstream in(token_file);
  if (!in) throw InvalidArgument(setting + ": cannot read " + token_file);
  std::ostringstream text;
  text << in.rdbuf();
  token_ = text.str();
  const char* space = " \t\r\n";
  token_.erase(token_.find_last_not_of(space) + 1);
  token_.erase(0, token_.find_first_not_of(space));
  if (token_.empty()) throw InvalidArgument(setting + ": " + token_file + " holds no token");
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < a.size(); ++i)
    diff |= static_cast<unsigned char>(a[i] ^ (b.empty() ? 0 : b[i % b.size()]));
  return diff == 0;
}

grpc::Status TokenAuth::check(const grpc::ServerContextBase& ctx) const {
  if (token_.empty()) {
    if (without_ == WithoutToken::kOpen) return grpc::Status::OK;
    const std::string peer = ctx.peer();
    const bool loopback = peer.rfind("ipv4:127.", 0) == 0 || peer.rfind("ipv6:[::1]", 0) == 0 ||
                          peer.rfind("ipv6:%5B::1%5D", 0) == 0 || peer.rfind("unix:", 0) == 0;
    if (loopback) return grpc::Status::OK;
    return {grpc::StatusCode::PERMISSION_DENIED,
            "admin RPCs are open to loopback clients only (the server has no " + setting_ + ")"};
  }
  const auto& metadata = ctx.client_metadata();
  const auto it = metadata.find("authorization");
  const std::string prefix = "Bearer ";
  if (it == metadata.end() || it->second.size() < prefix.size() ||
      std::string(it->second.data(), prefix.size()) != prefix)
    return {grpc::StatusCode::UNAUTHENTICATED, "authorization: 'Bearer <token>' metadata required"};
  const std::string given(it->second.data() + prefix.size(), it->second.size() - prefix.size());
  if (!constant_time_equal(given, token_))
    return {grpc::StatusCode::PERMISSION_DENIED, "authorization: wrong token"};
  return grpc::Status::OK;
}

}  // namespace motion::server
