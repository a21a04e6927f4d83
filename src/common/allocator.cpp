#include "common/allocator.h"

#include <malloc.h>

#include <cstdlib>
#include <cstring>

namespace ne {
void apply_tuned_malloc() {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
}

void tune_allocator() {
  const char* env = std::getenv("NE_MALLOC");
  if (env && std::strcmp(env, "default") == 0) return;
  apply_tuned_malloc();
}
}  // namespace ne
