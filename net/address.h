// Listen addresses, parsed once for every binary: `host:port` or `[v6]:port`.
// The port is required (0: the system picks one); a bare IPv6 literal, a
// missing or non-numeric port, or a host that is neither an IP literal nor a
// host name is an error naming the flag.
#pragma once

#include <string>

namespace capture::net {

struct Address {
  std::string host;  ///< without brackets: "127.0.0.1", "::1", "localhost"
  int port = 0;      ///< 0..65535; 0: pick one
  bool v6 = false;   ///< an IPv6 literal (written in brackets)
  bool loopback = false;  ///< 127.0.0.0/8, ::1 (or ::ffff:127.x.y.z), localhost
  bool wildcard = false;  ///< 0.0.0.0 or ::

  /// `host:port` or `[host]:port`, with `port` (default: this address's).
  std::string str(int port) const;
  std::string str() const { return str(port); }
};

/// Parses `text` given to `flag` (e.g. "--listen"); false with `error` naming both.
bool parse_address(const std::string& text, const std::string& flag, Address& out, std::string& error);

}  // namespace capture::net
