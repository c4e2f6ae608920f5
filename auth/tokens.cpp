#include "auth/tokens.h"

#include <fstream>
#include <sstream>

namespace capture::auth {

const char* to_string(Role r) {
  switch (r) {
    case Role::kViewer: return "viewer";
    case Role::kOperator: return "operator";
    case Role::kAdmin: return "admin";
  }
  return "?";
}

std::unique_ptr<Tokens> Tokens::load(const std::string& path, std::string& error) {
  auto t = std::make_unique<Tokens>();
  if (!read_file(path, *t, error)) return nullptr;
  return t;
}

bool Tokens::read_file(const std::string& path, Tokens& into, std::string& error) {
  std::ifstream f(path);
  if (!f) {
    error = "--tokens: cannot read " + path;
    return false;
  }
  std::map<std::string, int> line_of;  // token -> the line that gave it
  std::string line;
  for (int n = 1; std::getline(f, line); ++n) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream in(line);
    std::string token, role, name, extra;
    if (!(in >> token)) continue;
    const std::string at = path + ":" + std::to_string(n) + ": ";
    if (!(in >> role >> name) || (in >> extra)) {
      error = at + "expected `TOKEN ROLE NAME`";
      return false;
    }
    Identity id;
    id.name = name;
    if (role == "viewer") id.role = Role::kViewer;
    else if (role == "operator") id.role = Role::kOperator;
    else if (role == "admin") id.role = Role::kAdmin;
    else {
      error = at + "role must be viewer, operator or admin, got '" + role + "'";
      return false;
    }
    if (token.size() < 16) {
      error = at + "tokens must be at least 16 characters";
      return false;
    }
    const auto [it, fresh] = line_of.try_emplace(token, n);
    if (!fresh) {
      error = at + "this token is already given on line " + std::to_string(it->second) +
              ": each token must appear once (which role would it have?)";
      return false;
    }
    into.tokens_[token] = id;
  }
  if (into.tokens_.empty()) {
    error = path + ": no tokens";
    return false;
  }
  return true;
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

bool Tokens::check(const std::string& token, Identity& who) const {
  bool found = false;
  for (const auto& [t, id] : tokens_)  // every entry compared: no early exit to time
    if (same(t, token)) {
      who = id;
      found = true;
    }
  return found;
}

}  // namespace capture::auth
