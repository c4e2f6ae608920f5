#include "text/utf8.h"

#include <cstdio>

namespace capture::text {

std::size_t utf8_length(std::string_view s, std::size_t i, std::uint32_t& cp) {
  if (i >= s.size()) return 0;
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned char c = b(0);
  if (c < 0x80) return cp = c, 1;
  const std::size_t n = c >= 0xf0 && c <= 0xf4 ? 4 : c >= 0xe0 && c < 0xf0 ? 3 : c >= 0xc2 && c < 0xe0 ? 2 : 0;
  if (n == 0 || i + n > s.size()) return 0;
  cp = c & (0x7f >> n);
  for (std::size_t k = 1; k < n; ++k) {
    if ((b(k) & 0xc0) != 0x80) return 0;
    cp = (cp << 6) | (b(k) & 0x3f);
  }
  constexpr std::uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kMin[n] || !is_scalar_value(cp)) return 0;
  return n;
}

std::size_t invalid_utf8_at(std::string_view s) {
  std::uint32_t cp = 0;
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_length(s, i, cp);
    if (n == 0) return i;
    i += n;
  }
  return std::string_view::npos;
}

void append_utf8(std::string& out, std::uint32_t cp) {
  if (!is_scalar_value(cp)) cp = 0xfffd;
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xc0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3f));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xe0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (cp & 0x3f));
  } else {
    out += static_cast<char>(0xf0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3f));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (cp & 0x3f));
  }
}

namespace {

/// The offset of the first code point of `s` for which `pred` holds, or npos; bytes that are not UTF-8 are skipped.
template <class Pred>
std::size_t first_code_point(std::string_view s, Pred pred) {
  std::uint32_t cp = 0;
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_length(s, i, cp);
    if (n == 0) {
      ++i;
      continue;
    }
    if (pred(cp)) return i;
    i += n;
  }
  return std::string_view::npos;
}

}  // namespace

std::size_t control_at(std::string_view s) { return first_code_point(s, is_control); }

std::size_t bidi_control_at(std::string_view s) { return first_code_point(s, is_bidi_control); }

bool is_blank(std::string_view s) {
  return invalid_utf8_at(s) == std::string_view::npos &&
         first_code_point(s, [](std::uint32_t cp) { return !is_white_space(cp); }) == std::string_view::npos;
}

std::string_view utf8_prefix(std::string_view s, std::size_t max_bytes) {
  if (s.size() <= max_bytes) return s;
  std::size_t end = max_bytes;
  // Back up over continuation bytes to the start of the character that crosses the cut.
  while (end > 0 && (static_cast<unsigned char>(s[end]) & 0xc0) == 0x80) --end;
  // A lead byte at `end` begins the cut character: drop it. Bytes before it
  // that are not UTF-8 at all stay as they are (nothing here invents a boundary).
  return s.substr(0, end);
}

std::string truncate_utf8(std::string_view s, std::size_t max_bytes, std::string_view marker) {
  if (s.size() <= max_bytes) return std::string(s);
  const std::size_t room = max_bytes > marker.size() ? max_bytes - marker.size() : 0;
  std::string out(utf8_prefix(s, room));
  out.append(utf8_prefix(marker, max_bytes - out.size()));
  return out;
}

std::string repair_utf8(std::string_view s) {
  if (invalid_utf8_at(s) == std::string_view::npos) return std::string(s);
  std::string out;
  out.reserve(s.size() + 8);
  std::uint32_t cp = 0;
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_length(s, i, cp);
    if (n == 0) {
      out += "\xEF\xBF\xBD";
      ++i;
    } else {
      out.append(s.substr(i, n));
      i += n;
    }
  }
  return out;
}

std::string escape_control(std::string_view s, bool json) {
  std::string o;
  o.reserve(s.size() + 8);
  char b[16];
  for (std::size_t i = 0; i < s.size();) {
    std::uint32_t cp = 0;
    const std::size_t n = utf8_length(s, i, cp);
    if (n == 0) {  // not UTF-8: the byte, in hex (JSON text must be UTF-8)
      std::snprintf(b, sizeof b, json ? "\\ufffd" : "\\x%02x", static_cast<unsigned char>(s[i]));
      o += b;
      ++i;
      continue;
    }
    switch (cp) {
      case '\n': o += "\\n"; break;
      case '\r': o += "\\r"; break;
      case '\t': o += "\\t"; break;
      case '\\': o += "\\\\"; break;
      case '"':
        o += json ? "\\\"" : "\"";
        break;
      default:
        // C0, DEL and C1 controls (ESC starts a terminal sequence, 0x9b is CSI), and the bidirectional
        // formatting controls (U+202E shows what follows reversed).
        if (is_control(cp) || is_bidi_control(cp)) {
          std::snprintf(b, sizeof b, json ? "\\u%04x" : cp < 0x80 ? "\\x%02x" : "\\u%04x", static_cast<unsigned>(cp));
          o += b;
        } else {
          o.append(s.substr(i, n));
        }
    }
    i += n;
  }
  return o;
}

}  // namespace capture::text
