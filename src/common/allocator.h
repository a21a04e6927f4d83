#pragma once
// glibc malloc tuning for LibTorch on CPU: keep freed large activation buffers in the heap instead
// of unmapping them, so every training step does not page-fault fresh buffers in again (measured
// ~1.8x on CTR-GCN training, docs/perf.md). Set NE_MALLOC=default to keep glibc's defaults.
namespace ne {
void tune_allocator();        // apply_tuned_malloc() unless NE_MALLOC=default
void apply_tuned_malloc();    // the settings themselves (bench --malloc tuned)
}
