#pragma once
// Tagged log lines on stderr: NE_LOG_INFO("[train] epoch {}", e). Verbosity is process-wide.
#include <cstdio>

#include <fmt/format.h>

namespace ne::log {
enum class Level { quiet = 0, info = 1, debug = 2 };
Level level();
void set_level(Level l);
void write(Level l, const std::string& line);
// Put before every line (e.g. "[rank 1] " in a multi-process job).
void set_prefix(const std::string& prefix);
}  // namespace ne::log

#define NE_LOG_INFO(...) ::ne::log::write(::ne::log::Level::info, fmt::format(__VA_ARGS__))
#define NE_LOG_DEBUG(...) ::ne::log::write(::ne::log::Level::debug, fmt::format(__VA_ARGS__))
#define NE_LOG_WARN(...) ::ne::log::write(::ne::log::Level::quiet, "warning: " + fmt::format(__VA_ARGS__))
