// The gRPC face of auth/tokens.h: the caller's identity from
// `authorization: Bearer TOKEN` metadata, and roles as gRPC status codes.
// Missing or unknown tokens: UNAUTHENTICATED; a role short of the action:
// PERMISSION_DENIED. (Target capture_auth_grpc; the dashboard links only capture_auth.)
#pragma once

#include <grpcpp/grpcpp.h>

#include "auth/tokens.h"

namespace capture::auth {

class Auth : public Tokens {
 public:
  /// No tokens: everyone is the local admin.
  Auth() = default;
  /// Loads a tokens file; nullptr with `error` naming the file and line.
  static std::unique_ptr<Auth> load(const std::string& path, std::string& error);
  /// Who is calling, from `authorization: Bearer TOKEN`.
  grpc::Status authenticate(const grpc::ServerContext* ctx, Identity& who) const;
};

/// OK if `who` may do `action` (which needs at least `min`), else PERMISSION_DENIED.
grpc::Status require(const Identity& who, Role min, const std::string& action);

}  // namespace capture::auth

namespace capture::server {
using auth::Auth;
using auth::Identity;
using auth::require;
using auth::Role;
}  // namespace capture::server
