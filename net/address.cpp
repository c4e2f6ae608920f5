#include "net/address.h"

#include <arpa/inet.h>

#include <cctype>

namespace capture::net {

std::string Address::str(int p) const {
  return (v6 ? "[" + host + "]" : host) + ":" + std::to_string(p);
}

namespace {

bool host_name(const std::string& h) {
  if (h.empty() || h.size() > 253 || h.front() == '-' || h.front() == '.') return false;
  for (char c : h)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '.') return false;
  return true;
}

}  // namespace

bool parse_address(const std::string& text, const std::string& flag, Address& out, std::string& error) {
  const std::string form = flag + " '" + text + "': ";
  Address a;
  std::string port;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string::npos) {
      error = form + "an IPv6 address opened with '[' needs its ']' (e.g. [::1]:8080)";
      return false;
    }
    a.host = text.substr(1, close - 1);
    if (close + 1 >= text.size() || text[close + 1] != ':') {
      error = form + "a port is required after ']' (e.g. [::1]:8080; 0 picks one)";
      return false;
    }
    port = text.substr(close + 2);
    in6_addr a6;
    if (inet_pton(AF_INET6, a.host.c_str(), &a6) != 1) {
      error = form + "'" + a.host + "' is not an IPv6 address";
      return false;
    }
    a.v6 = true;
    const bool mapped = IN6_IS_ADDR_V4MAPPED(&a6);
    a.loopback = IN6_IS_ADDR_LOOPBACK(&a6) || (mapped && a6.s6_addr[12] == 127);
    a.wildcard = IN6_IS_ADDR_UNSPECIFIED(&a6);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos) {
      error = form + "expected host:port (e.g. 127.0.0.1:8080; port 0 picks one)";
      return false;
    }
    a.host = text.substr(0, colon);
    port = text.substr(colon + 1);
    if (a.host.find(':') != std::string::npos) {
      error = form + "an IPv6 address goes in brackets: [" + a.host + "]:" + port;
      return false;
    }
    in_addr a4;
    if (inet_pton(AF_INET, a.host.c_str(), &a4) == 1) {
      const uint32_t ip = ntohl(a4.s_addr);
      a.loopback = (ip >> 24) == 127;
      a.wildcard = ip == 0;
    } else if (host_name(a.host)) {
      bool numeric = true;  // "127.1" or "1.2.3.999": not a name, not an address
      for (char c : a.host) numeric = numeric && (std::isdigit(static_cast<unsigned char>(c)) || c == '.');
      if (numeric) {
        error = form + "'" + a.host + "' is not an IPv4 address (four numbers 0-255)";
        return false;
      }
      a.loopback = a.host == "localhost";
    } else {
      error = form + "'" + a.host + "' is neither an IP address nor a host name";
      return false;
    }
  }
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(port) > 65535) {
    error = form + "the port must be a number 0..65535 (0 picks one), got '" + port + "'";
    return false;
  }
  a.port = std::stoi(port);
  out = a;
  return true;
}

}  // namespace capture::net
