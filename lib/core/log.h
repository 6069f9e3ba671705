// Leveled logging to stderr in the house style: "<program>: <level>: <message>".
#pragma once

#include <fmt/format.h>

#include <string>
#include <string_view>

namespace gala::log {

enum class Level { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

/// Name printed before every message (a tool sets its own name, e.g. "gala-check").
void set_program(std::string name);
const std::string& program();
/// Messages below `level` are dropped. Default kInfo; --quiet sets kWarning.
void set_level(Level level);
Level level();
/// Writes one line; thread-safe (lines from different threads never interleave).
void write(Level level, std::string_view message);

template <typename... Args>
void debug(fmt::format_string<Args...> f, Args&&... args) {
  if (level() <= Level::kDebug) write(Level::kDebug, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void info(fmt::format_string<Args...> f, Args&&... args) {
  if (level() <= Level::kInfo) write(Level::kInfo, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void warn(fmt::format_string<Args...> f, Args&&... args) {
  if (level() <= Level::kWarning) write(Level::kWarning, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void error(fmt::format_string<Args...> f, Args&&... args) {
  if (level() <= Level::kError) write(Level::kError, fmt::format(f, std::forward<Args>(args)...));
}

}  // namespace gala::log
