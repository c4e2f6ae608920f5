// Bearer tokens with roles, shared by capture-server (gRPC) and
// capture-dashboard (HTTP). No transport here: auth/grpc_auth.h adds the gRPC
// face (metadata, Status codes) in a target of its own.
//
// Tokens file: one `TOKEN ROLE NAME` per line (# comments). Roles:
//   viewer    GetRun, ListRuns, WatchRun, GetRunResult, ValidateScenario
//   operator  also SubmitScenario, and CancelRun of its own runs
//   admin     everything, including cancelling anyone's run
// Without a tokens file every caller is the local admin (the single-user
// loopback default). A token listed twice is an error naming both lines.
#pragma once

#include <map>
#include <memory>
#include <string>

namespace capture::auth {

enum class Role { kViewer = 1, kOperator = 2, kAdmin = 3 };
const char* to_string(Role r);

struct Identity {
  std::string name = "local";
  Role role = Role::kAdmin;
};

class Tokens {
 public:
  /// No tokens: everyone is the local admin.
  Tokens() = default;
  virtual ~Tokens() = default;
  /// Loads a tokens file; nullptr with `error` naming the file and line.
  static std::unique_ptr<Tokens> load(const std::string& path, std::string& error);

  bool enabled() const { return !tokens_.empty(); }
  /// The identity of a bare token. False if unknown (constant time in the token's bytes).
  bool check(const std::string& token, Identity& who) const;

 protected:
  /// Fills `into` from the file; false with `error` naming the line.
  static bool read_file(const std::string& path, Tokens& into, std::string& error);

 private:
  std::map<std::string, Identity> tokens_;
};

/// True if `who` may do what needs at least `min`.
inline bool allowed(const Identity& who, Role min) { return static_cast<int>(who.role) >= static_cast<int>(min); }

}  // namespace capture::auth
