#include "server/auth.h"

#include <fstream>
#include <sstream>

namespace capture::server {

const char* to_string(Role r) {
  switch (r) {
    case Role::kViewer: return "viewer";
    case Role::kOperator: return "operator";
    case Role::kAdmin: return "admin";
  }
  return "?";
}

std::unique_ptr<Auth> Auth::load(const std::string& path, std::string& error) {
  std::ifstream f(path);
  if (!f) {
    error = "--tokens: cannot read " + path;
    return nullptr;
  }
  auto a = std::make_unique<Auth>();
  std::string line;
  for (int n = 1; std::getline(f, line); ++n) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream in(line);
    std::string token, role, name, extra;
    if (!(in >> token)) continue;
    if (!(in >> role >> name) || (in >> extra)) {
      error = path + ":" + std::to_string(n) + ": expected `TOKEN ROLE NAME`";
      return nullptr;
    }
    Identity id;
    id.name = name;
    if (role == "viewer") id.role = Role::kViewer;
    else if (role == "operator") id.role = Role::kOperator;
    else if (role == "admin") id.role = Role::kAdmin;
    else {
      error = path + ":" + std::to_string(n) + ": role must be viewer, operator or admin, got '" + role + "'";
      return nullptr;
    }
    if (token.size() < 16) {
      error = path + ":" + std::to_string(n) + ": tokens must be at least 16 characters";
      return nullptr;
    }
    a->tokens_[token] = id;
  }
  if (a->tokens_.empty()) {
    error = path + ": no tokens";
    return nullptr;
  }
  return a;
}

namespace {
/// Constant-time comparison, so a token cannot be guessed byte by byte.
bool same(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}
}  // namespace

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

bool Auth::check(const std::string& token, Identity& who) const {
  bool found = false;
  for (const auto& [t, id] : tokens_)  // every entry compared: no early exit to time
    if (same(t, token)) {
      who = id;
      found = true;
    }
  return found;
}

grpc::Status require(const Identity& who, Role min, const std::string& action) {
  if (static_cast<int>(who.role) >= static_cast<int>(min)) return grpc::Status::OK;
  return {grpc::StatusCode::PERMISSION_DENIED, action + " needs the " + to_string(min) + " role; " + who.name + " is " +
                                                   to_string(who.role)};
}

}  // namespace capture::server
