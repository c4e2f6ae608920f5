#include "server/log.h"

#include <spdlog/sinks/stdout_sinks.h>

#include "scenario/scenario_io.h"

namespace capture::server {
namespace {
LogFormat g_format = LogFormat::kText;

}  // namespace

std::string escape_log_value(std::string_view s, LogFormat format) {
  return io::escape_control(s, format == LogFormat::kJson);
}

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
  // Every value escaped: a client's string (request_id, scenario name, token
  // name) can neither end the line nor drive the terminal that shows it.
  const std::string m = escape_log_value(msg, g_format);
  if (g_format == LogFormat::kJson) {
    if (run_id.empty())
      spdlog::log(lvl, R"("msg":"{}")", m);
    else
      spdlog::log(lvl, R"("run_id":"{}","msg":"{}")", escape_log_value(run_id, g_format), m);
  } else {
    if (run_id.empty()) spdlog::log(lvl, "{}", m);
    else spdlog::log(lvl, "run={} {}", escape_log_value(run_id, g_format), m);
  }
}

void log_sweep(spdlog::level::level_enum lvl, std::string_view sweep_id, std::string_view msg) {
  const std::string m = escape_log_value(msg, g_format);
  const std::string id = escape_log_value(sweep_id, g_format);
  if (g_format == LogFormat::kJson) spdlog::log(lvl, R"("sweep_id":"{}","msg":"{}")", id, m);
  else spdlog::log(lvl, "sweep={} {}", id, m);
}

}  // namespace capture::server
