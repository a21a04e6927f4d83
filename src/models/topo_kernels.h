#pragma once
// Hand-written kernels for CTR-GCN's channel-wise topology product, one (n, c) slice at a time:
//   y[t, u]    = sum_k sum_v x[k, t, v] * a[k, u, v]      (forward)
//   dx[k, t, v] = sum_u dy[t, u] * a[k, u, v]             (backward, input)
//   da[k, u, v] = sum_t dy[t, u] * x[k, t, v]             (backward, topology)
// x: (K, T, V), a: (K, U, V), y/dy: (T, U), all contiguous float32. LibTorch's CPU bmm without
// MKL loops over the N·C batch calling one tiny GEMM each (~3-4 GFLOP/s here); these keep the
// small operand in L1 and the accumulators in registers. Built three times (baseline, AVX2/FMA,
// AVX-512) with row blockings chosen per build; the widest the CPU runs is used. Every build sums
// each output element in the same order, so the two FMA builds (AVX2, AVX-512) give bit-identical
// results; the baseline build rounds each product before adding it (last-bit differences).
// No torch here: plain loops, so the file compiles in a second.
#include <cstdint>
#include <string>

namespace ne::models::topo {

// Largest sizes the kernels handle: U <= kMaxU, K * V <= kMaxKV; callers fall back to bmm beyond.
constexpr std::int64_t kMaxU = 32;
constexpr std::int64_t kMaxKV = 96;

// Scratch floats a thread needs for one call of any kernel below.
std::int64_t scratch_floats(std::int64_t K, std::int64_t T, std::int64_t V, std::int64_t U);

// The build in use: "plain", "avx2" or "avx512" (default: the widest this CPU runs, or the one
// NE_TOPO_ISA names). use_isa switches to another; false when this CPU or compiler lacks it.
const char* active_isa();
bool use_isa(const std::string& isa);

// Runs body(b0, b1) over [0, B) split across `threads` OpenMP threads (the LibTorch intra-op
// count). Here and not through at::parallel_for: ATen's OpenMP parallel_for is an inline header
// function, so in a translation unit compiled without -fopenmp it silently runs serially; this
// file is compiled with OpenMP (serial when the compiler has none).
void parallel_slices(std::int64_t B, int threads, void (*body)(void* ctx, std::int64_t b0, std::int64_t b1), void* ctx);

void forward(const float* x, const float* a, float* y, std::int64_t K, std::int64_t T, std::int64_t V, std::int64_t U,
             float* scratch);
void backward_x(const float* dy, const float* a, float* dx, std::int64_t K, std::int64_t T, std::int64_t V,
                std::int64_t U, float* scratch);
void backward_a(const float* dy, const float* x, float* da, std::int64_t K, std::int64_t T, std::int64_t V,
                std::int64_t U, float* scratch);

}  // namespace ne::models::topo
