// Structured logging through spdlog: text or JSON lines, with the run id on
// every line that concerns a run.
#pragma once

#include <spdlog/spdlog.h>

#include <string>
#include <string_view>

namespace capture::server {

enum class LogFormat { kText, kJson };

/// Configures the default logger (stderr). level: trace|debug|info|warn|error.
bool setup_logging(const std::string& level, LogFormat format, std::string& error);

/// A value as a log line shows it: control characters (C0, DEL, C1) escaped
/// (\n, \t, \xNN, \u009b), bytes that are not UTF-8 as \xNN (text) or
/// U+FFFD (JSON); for JSON, quotes and backslashes too. log() applies it to
/// every value, so a line is always one line.
std::string escape_log_value(std::string_view s, LogFormat format);

/// One line. run_id may be empty for server-wide lines.
void log(spdlog::level::level_enum lvl, std::string_view run_id, std::string_view msg);

/// A line about a sweep: "sweep_id" (JSON) or "sweep=ID" (text) instead of the run id.
void log_sweep(spdlog::level::level_enum lvl, std::string_view sweep_id, std::string_view msg);

inline void info(std::string_view run_id, std::string_view msg) { log(spdlog::level::info, run_id, msg); }
inline void warn(std::string_view run_id, std::string_view msg) { log(spdlog::level::warn, run_id, msg); }
inline void error(std::string_view run_id, std::string_view msg) { log(spdlog::level::err, run_id, msg); }

}  // namespace capture::server
