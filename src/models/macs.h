#pragma once
// Analytic multiply-accumulate counting: while a MacCount is alive on this thread, the model
// code adds the MACs of every conv / linear / graph product it evaluates, counted in the form
// the reference Python code evaluates them (so the number does not depend on our fusions).
#include <cstdint>

namespace ne::models {

struct MacCount {
  MacCount();
  ~MacCount();
  MacCount(const MacCount&) = delete;
  MacCount& operator=(const MacCount&) = delete;
  int64_t total = 0;
};
void add_macs(int64_t n);  // no-op unless a MacCount is active

}  // namespace ne::models
