#pragma once
// UTF-8 text rules (RFC 3629): every text that reaches a protobuf `string`
// is well-formed UTF-8. Decoding, boundary-safe cuts, and a lossy repair for
// bytes a store already holds.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace capture::text {

/// Length (1 to 4) of the well-formed UTF-8 sequence at s[i], with its code
/// point in `cp`; 0 if none starts there (a stray continuation byte, an
/// overlong form, a surrogate, beyond U+10FFFF, or a sequence cut by the end).
std::size_t utf8_length(std::string_view s, std::size_t i, std::uint32_t& cp);

/// Offset of the first byte that starts no well-formed sequence, or npos.
std::size_t invalid_utf8_at(std::string_view s);

/// A Unicode scalar value: 0..U+10FFFF without the surrogates U+D800..U+DFFF.
constexpr bool is_scalar_value(std::uint32_t cp) { return cp <= 0x10ffff && (cp < 0xd800 || cp > 0xdfff); }

/// C0 (U+0000..U+001F), DEL (U+007F) and C1 (U+0080..U+009F) controls.
constexpr bool is_control(std::uint32_t cp) { return cp < 0x20 || (cp >= 0x7f && cp <= 0x9f); }

/// Bidirectional formatting controls: U+061C (Arabic letter mark), U+200E and U+200F (LRM, RLM), U+202A..U+202E
/// (embeddings, overrides) and U+2066..U+2069 (isolates). They reorder what a reader sees: "abc\u202Efed" shows
/// as "abcdef".
constexpr bool is_bidi_control(std::uint32_t cp) {
  return cp == 0x061c || cp == 0x200e || cp == 0x200f || (cp >= 0x202a && cp <= 0x202e) || (cp >= 0x2066 && cp <= 0x2069);
}

/// Unicode White_Space: U+0009..U+000D, U+0020, U+0085, U+00A0, U+1680, U+2000..U+200A, U+2028, U+2029, U+202F,
/// U+205F, U+3000.
constexpr bool is_white_space(std::uint32_t cp) {
  return (cp >= 0x09 && cp <= 0x0d) || cp == 0x20 || cp == 0x85 || cp == 0xa0 || cp == 0x1680 || (cp >= 0x2000 && cp <= 0x200a) ||
         cp == 0x2028 || cp == 0x2029 || cp == 0x202f || cp == 0x205f || cp == 0x3000;
}

/// Appends the UTF-8 encoding of the scalar value `cp` (U+FFFD if it is not one).
void append_utf8(std::string& out, std::uint32_t cp);

/// The first code point of `s` that is a control (see is_control), as an
/// offset, or npos. Bytes that are not UTF-8 are skipped (check them apart).
std::size_t control_at(std::string_view s);

/// The first bidirectional formatting control of `s` (see is_bidi_control), as an offset, or npos. Bytes that are
/// not UTF-8 are skipped.
std::size_t bidi_control_at(std::string_view s);

/// True when `s` is empty or every character of it is white space (is_white_space): a name no reader can see.
bool is_blank(std::string_view s);

/// At most `max_bytes` of `s`, cut on a character boundary (never inside a
/// multi-byte sequence).
std::string_view utf8_prefix(std::string_view s, std::size_t max_bytes);

/// `s` cut to at most `max_bytes` on a character boundary; when it had to be
/// cut, `marker` follows (its bytes count towards the limit).
std::string truncate_utf8(std::string_view s, std::size_t max_bytes, std::string_view marker = " [truncated]");

/// `s` with every byte that starts no well-formed sequence replaced by U+FFFD
/// (one per byte: a reader sees where the damage is). Valid text is returned as is.
std::string repair_utf8(std::string_view s);

/// `s` for a message or a log line: control characters escaped (\n, \t,
/// \\, \x1b, \u009b), bidirectional formatting controls too (\u202e), bytes
/// that are not UTF-8 as \xNN; with `json`, for a
/// JSON string: quotes escaped, controls as \u00NN, U+FFFD for bytes that are
/// not UTF-8.
std::string escape_control(std::string_view s, bool json = false);

}  // namespace capture::text
