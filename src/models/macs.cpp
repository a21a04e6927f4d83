#include "models/macs.h"

namespace ne::models {
namespace {
thread_local MacCount* g_active = nullptr;
}
MacCount::MacCount() { g_active = this; }
MacCount::~MacCount() { g_active = nullptr; }
void add_macs(int64_t n) {
  if (g_active) g_active->total += n;
}
}  // namespace ne::models
