// Access control for the gRPC API: bearer tokens with roles.
//
// Tokens file: one `TOKEN ROLE NAME` per line (# comments). Roles:
//   viewer    GetRun, ListRuns, WatchRun, GetRunResult, ValidateScenario
//   operator  also SubmitScenario, and CancelRun of its own runs
//   admin     everything, including cancelling anyone's run
// Without a tokens file every caller is the local admin (the single-user
// loopback default). Missing or unknown tokens: UNAUTHENTICATED; a role
// short of the action: PERMISSION_DENIED.
#pragma once

#include <grpcpp/grpcpp.h>

#include <map>
#include <memory>
#include <string>

namespace capture::server {

enum class Role { kViewer = 1, kOperator = 2, kAdmin = 3 };
const char* to_string(Role r);

struct Identity {
  std::string name = "local";
  Role role = Role::kAdmin;
};

class Auth {
 public:
  /// No tokens: everyone is the local admin.
  Auth() = default;
  /// Loads a tokens file; nullptr with `error` naming the line.
  static std::unique_ptr<Auth> load(const std::string& path, std::string& error);

  bool enabled() const { return !tokens_.empty(); }
  /// Who is calling, from `authorization: Bearer TOKEN`.
  grpc::Status authenticate(const grpc::ServerContext* ctx, Identity& who) const;
  /// The identity of a bare token (the dashboard's HTTP requests). False if unknown.
  bool check(const std::string& token, Identity& who) const;

 private:
  std::map<std::string, Identity> tokens_;
};

/// OK if `who` may do `action` (which needs at least `min`), else PERMISSION_DENIED.
grpc::Status require(const Identity& who, Role min, const std::string& action);

}  // namespace capture::server
