// What both store backends share: URI redaction, state names, the records'
// clock, the idempotent insert and the per-thread result code. The backend
// choice (open_store) is server/open_store.cpp, above the backends.
#include "server/store.h"

#include "text/utf8.h"

#include <string_view>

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

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

int Store::last_code() const { return t_last_code; }
void Store::set_code(int code) { t_last_code = code; }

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

namespace {

/// RFC 3986 percent-decoding (libpq decodes URI keys and values so); a
/// malformed escape is kept as written.
std::string percent_decode(std::string_view s) {
  std::string out;
  const auto hex = [](char c) {
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out += static_cast<char>(hex(s[i + 1]) * 16 + hex(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

/// The URI query keys whose values are shown (after percent-decoding the key).
bool shown_key(const std::string& key) {
  static const char* const kShown[] = {"host", "port", "dbname", "user", "sslmode", "sslrootcert",
                                       "connect_timeout", "statement_timeout"};
  for (const char* k : kShown)
    if (key == k) return true;
  return false;
}

/// Free text (libpq's messages): every "key=value" whose decoded key is not
/// shown gets its value replaced by ***.
std::string redact_pairs(const std::string& in) {
  std::string out = in;
  for (std::size_t pos = 0; (pos = out.find('=', pos)) != std::string::npos;) {
    std::size_t k = pos;
    while (k > 0 && std::string_view("?& \"'\t").find(out[k - 1]) == std::string_view::npos) --k;
    const std::string key = percent_decode(std::string_view(out).substr(k, pos - k));
    const std::size_t v = pos + 1;
    std::size_t end = out.find_first_of("& \"'\t", v);
    if (end == std::string::npos) end = out.size();
    if (!key.empty() && !shown_key(key) && end > v) {
      out.replace(v, end - v, "***");
      end = v + 3;
    }
    pos = end;
  }
  return out;
}

}  // namespace

std::string redact_uri_parse_error(const std::string& message) {
  std::string out;
  for (std::size_t i = 0; i < message.size();) {
    const std::size_t open = message.find('"', i);
    const std::size_t close = open == std::string::npos ? std::string::npos : message.find('"', open + 1);
    if (close == std::string::npos) {  // no quoted piece left (an unclosed quote hides the rest)
      out += open == std::string::npos ? message.substr(i) : message.substr(i, open - i) + "\"***";
      break;
    }
    out += message.substr(i, open - i) + "\"***\"";
    i = close + 1;
  }
  return redact_uri(out);
}

std::string redact_uri(const std::string& uri) {
  const auto scheme = uri.find("://");
  if (scheme == std::string::npos) return text::escape_control(redact_pairs(uri));  // not a URI: free text
  // scheme://[user[:password]@]hostspec[/dbname][?key=value&...]
  std::string out = uri.substr(0, scheme + 3);
  std::size_t i = scheme + 3;
  const std::size_t auth_end = std::min(uri.find_first_of("/?", i), uri.size());
  const std::size_t at = uri.rfind('@', auth_end == 0 ? 0 : auth_end - 1);
  if (at != std::string::npos && at >= i && at < auth_end) {
    const std::size_t colon = uri.find(':', i);
    if (colon != std::string::npos && colon < at) {
      out += uri.substr(i, colon - i) + ":***@";
    } else {
      out += uri.substr(i, at + 1 - i);
    }
    i = at + 1;
  }
  const std::size_t q = uri.find('?', i);
  out += uri.substr(i, (q == std::string::npos ? uri.size() : q) - i);  // hostspec and dbname
  if (q != std::string::npos) {
    out += '?';
    std::size_t p = q + 1;
    while (p <= uri.size()) {
      const std::size_t amp = std::min(uri.find('&', p), uri.size());
      const std::string_view pair = std::string_view(uri).substr(p, amp - p);
      const std::size_t eq = pair.find('=');
      const std::string key = percent_decode(pair.substr(0, eq));
      if (eq == std::string_view::npos || shown_key(key)) {
        out += pair;
      } else {
        out += std::string(pair.substr(0, eq)) + "=***";
      }
      if (amp >= uri.size()) break;
      out += '&';
      p = amp + 1;
    }
  }
  return text::escape_control(out);
}

}  // namespace capture::server
