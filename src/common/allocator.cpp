#include "common/allocator.h"

#include <malloc.h>

#include <cstdlib>
#include <cstring>

namespace ne {
void apply_tuned_malloc() {
  // Serve every block from the heap and never give freed memory back, so a training or inference
  // step reuses the pages the previous step faulted in. glibc caps M_MMAP_THRESHOLD at 32 MiB on
  // 64-bit (larger values are accepted and ignored), so activations above that were mmap'ed and
  // page-faulted afresh every step (batch 64: ~300k faults a step); M_MMAP_MAX = 0 turns mmap
  // off, M_TRIM_THRESHOLD = -1 turns trimming off.
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_TOP_PAD, 64 << 20);
}

void tune_allocator() {
  const char* env = std::getenv("NE_MALLOC");
  if (env && std::strcmp(env, "default") == 0) return;
  apply_tuned_malloc();
}
}  // namespace ne
