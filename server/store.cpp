// What both store backends share: the backend choice (open_store), URI
// redaction, state names and the per-thread result code.
#include "server/store.h"

#include <string_view>

#include "server/store_sqlite.h"
#ifdef CAPTURE_HAVE_POSTGRES
#include "server/store_postgres.h"
#endif

namespace capture::server {
namespace {
thread_local int t_last_code = kStoreOk;
}  // namespace

const char* to_string(RunStateCode s) {
  switch (s) {
    case RunStateCode::kQueued: return "QUEUED";
    case RunStateCode::kRunning: return "RUNNING";
    case RunStateCode::kDone: return "DONE";
    case RunStateCode::kFailed: return "FAILED";
    case RunStateCode::kCancelled: return "CANCELLED";
  }
  return "?";
}

bool is_terminal(RunStateCode s) {
  return s == RunStateCode::kDone || s == RunStateCode::kFailed || s == RunStateCode::kCancelled;
}

int Store::last_code() const { return t_last_code; }
void Store::set_code(int code) { t_last_code = code; }

std::unique_ptr<Store> Store::open(const std::string& data_dir, Sync sync, std::string& error) {
  return SqliteStore::open(data_dir, sync, error);
}

bool Store::insert_or_get(RunRecord& r, bool& existed, std::string& error, int& code) {
  existed = false;
  if (insert(r, error, code)) return true;
  // The unique index (owner, request_id) refused it: a concurrent insert, on
  // this replica or another, committed first (the index waits for it).
  if (code != kStoreConstraint || r.request_id.empty()) return false;
  auto stored = find_by_request_id(r.owner, r.request_id);
  if (!stored) return false;
  r = std::move(*stored);
  existed = true;
  code = kStoreOk;
  error.clear();
  set_code(kStoreOk);
  return true;
}

bool is_postgres_uri(const std::string& uri) {
  return uri.rfind("postgres://", 0) == 0 || uri.rfind("postgresql://", 0) == 0;
}

std::string redact_uri(const std::string& uri) {
  std::string out = uri;
  // scheme://user:password@host -> scheme://user:***@host
  const auto scheme = out.find("://");
  if (scheme != std::string::npos) {
    const auto start = scheme + 3;
    const auto at = out.find('@', start);
    const auto slash = out.find('/', start);
    if (at != std::string::npos && (slash == std::string::npos || at < slash)) {
      const auto colon = out.find(':', start);
      if (colon != std::string::npos && colon < at) out.replace(colon + 1, at - colon - 1, "***");
    }
  }
  // ...?password=secret&... -> password=***
  for (std::size_t pos = 0; (pos = out.find("password=", pos)) != std::string::npos;) {
    const bool key_start = pos == 0 || std::string_view("?& \"'").find(out[pos - 1]) != std::string_view::npos;
    pos += 9;
    if (!key_start) continue;
    const auto end = out.find_first_of("& \"'", pos);
    out.replace(pos, (end == std::string::npos ? out.size() : end) - pos, "***");
  }
  return out;
}

std::unique_ptr<Store> open_store(const StoreOptions& o, std::string& error) {
  if (o.uri.empty() || o.uri == "sqlite" || o.uri == "default") return SqliteStore::open(o.data_dir, o.sync, error);
  if (is_postgres_uri(o.uri)) {
#ifdef CAPTURE_HAVE_POSTGRES
    return PostgresStore::open(o, error);
#else
    error = "--store " + redact_uri(o.uri) + ": this server was built without PostgreSQL (libpq)";
    return nullptr;
#endif
  }
  error = "--store " + redact_uri(o.uri) + ": must be sqlite or a postgres:// / postgresql:// URI";
  return nullptr;
}

}  // namespace capture::server
