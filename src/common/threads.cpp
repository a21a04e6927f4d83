#include "common/threads.h"

#include <algorithm>
#include <cstdlib>
#include <string>
#include <thread>

namespace ne {

namespace {
int from_env(const char* name) {
  const char* v = std::getenv(name);
  if (!v || !*v) return 0;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  if (*end != '\0' || n <= 0 || n > 4096) return 0;
  return static_cast<int>(n);
}
}  // namespace

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  for (const char* name : {"NE_THREADS", "OMP_NUM_THREADS"})
    if (int n = from_env(name)) return n;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace ne
