#include "auth/grpc_auth.h"

namespace capture::auth {

std::unique_ptr<Auth> Auth::load(const std::string& path, std::string& error) {
  auto a = std::make_unique<Auth>();
  if (!read_file(path, *a, error)) return nullptr;
  return a;
}

grpc::Status Auth::authenticate(const grpc::ServerContext* ctx, Identity& who) const {
  if (!enabled()) {
    who = Identity{};
    return grpc::Status::OK;
  }
  const auto& md = ctx->client_metadata();
  const auto it = md.find("authorization");
  if (it == md.end()) return {grpc::StatusCode::UNAUTHENTICATED, "missing `authorization: Bearer TOKEN` metadata"};
  const std::string value(it->second.data(), it->second.size());
  static const std::string kBearer = "Bearer ";
  if (value.compare(0, kBearer.size(), kBearer) != 0)
    return {grpc::StatusCode::UNAUTHENTICATED, "authorization must be `Bearer TOKEN`"};
  if (check(value.substr(kBearer.size()), who)) return grpc::Status::OK;
  return {grpc::StatusCode::UNAUTHENTICATED, "unknown token"};
}

grpc::Status require(const Identity& who, Role min, const std::string& action) {
  if (allowed(who, min)) return grpc::Status::OK;
  return {grpc::StatusCode::PERMISSION_DENIED, action + " needs the " + to_string(min) + " role; " + who.name + " is " +
                                                   to_string(who.role)};
}

}  // namespace capture::auth
