#include "server/log.h"

#include <spdlog/sinks/stdout_sinks.h>

namespace capture::server {
namespace {
LogFormat g_format = LogFormat::kText;

std::string json_escape(std::string_view s) {
  std::string o;
  o.reserve(s.size() + 8);
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += c;
        }
    }
  }
  return o;
}
}  // namespace

bool setup_logging(const std::string& level, LogFormat format, std::string& error) {
  const auto lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off") {
    error = "--log-level: unknown level '" + level + "' (trace, debug, info, warn, error, off)";
    return false;
  }
  auto logger = spdlog::stderr_logger_mt("capture");
  spdlog::set_default_logger(logger);
  spdlog::set_level(lvl);
  g_format = format;
  if (format == LogFormat::kJson)
    spdlog::set_pattern(R"({"time":"%Y-%m-%dT%H:%M:%S.%fZ","level":"%l",%v})", spdlog::pattern_time_type::utc);
  else
    spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  spdlog::flush_on(spdlog::level::info);
  return true;
}

void log(spdlog::level::level_enum lvl, std::string_view run_id, std::string_view msg) {
  if (g_format == LogFormat::kJson) {
    if (run_id.empty())
      spdlog::log(lvl, R"("msg":"{}")", json_escape(msg));
    else
      spdlog::log(lvl, R"("run_id":"{}","msg":"{}")", json_escape(run_id), json_escape(msg));
  } else {
    if (run_id.empty()) spdlog::log(lvl, "{}", msg);
    else spdlog::log(lvl, "run={} {}", run_id, msg);
  }
}

}  // namespace capture::server
