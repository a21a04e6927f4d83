#include "common/log.h"

#include <atomic>
#include <mutex>

namespace ne::log {
namespace {
std::atomic<int> g_level{static_cast<int>(Level::info)};
std::mutex g_mutex;
std::string g_prefix;
}  // namespace

void set_prefix(const std::string& prefix) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_prefix = prefix;
}

Level level() { return static_cast<Level>(g_level.load()); }
void set_level(Level l) { g_level.store(static_cast<int>(l)); }

void write(Level l, const std::string& line) {
  if (static_cast<int>(l) > g_level.load()) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  if (!g_prefix.empty()) std::fputs(g_prefix.c_str(), stderr);
  std::fputs(line.c_str(), stderr);
  std::fputc('\n', stderr);
  std::fflush(stderr);
}
}  // namespace ne::log
