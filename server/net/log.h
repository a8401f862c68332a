// Structured logs on stderr, one key=value line per event:
//   ts=2026-01-02T03:04:05.678Z level=info event=session_end model=bunny peer=127.0.0.1 ...
// Each line goes out in one write, so lines from different threads do not interleave.
#pragma once

#include <string>
#include <string_view>

namespace pm {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3, kOff = 4 };

// "debug", "info", "warn", "error", "off"; false for anything else.
bool parse_log_level(std::string_view name, LogLevel* level);
void set_log_level(LogLevel level);
bool log_enabled(LogLevel level);

// Writes "ts=... level=... event=<event> <fields>" if `level` is enabled. `fields` is the rest
// of the line, already key=value formatted (use log_value for values that may contain spaces).
void log_event(LogLevel level, std::string_view event, std::string_view fields = {});

// A value for a key=value field: as it is when it has no space, quote or control byte, else
// double-quoted with those escaped (so a peer's bytes cannot forge a log line).
std::string log_value(std::string_view value);

}  // namespace pm
