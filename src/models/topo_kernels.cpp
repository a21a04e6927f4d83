#include "models/topo_kernels.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace ne::models::topo {

namespace {

constexpr std::int64_t P = kMaxU;   // padded U
constexpr std::int64_t Q = kMaxKV;  // padded K*V

// Every kernel computes each output element with the same summation order whatever its row
// blocking R, so the AVX2 and AVX-512 builds (both FMA) give bit-identical results.

// forward: at (K*V, P) = a transposed and zero padded; R rows of y per pass so every element of
// `at` loaded is used R times (a T not divisible by R recomputes the last row in the spare slots).
template <int R>
inline __attribute__((always_inline)) void forward_body(const float* x, const float* a, float* y, std::int64_t K,
                                                        std::int64_t T, std::int64_t V, std::int64_t U, float* at) {
  std::memset(at, 0, sizeof(float) * K * V * P);
  for (std::int64_t k = 0; k < K; ++k)
    for (std::int64_t u = 0; u < U; ++u)
      for (std::int64_t v = 0; v < V; ++v) at[(k * V + v) * P + u] = a[(k * U + u) * V + v];
  for (std::int64_t t = 0; t < T; t += R) {
    std::int64_t tr[R];
    for (int r = 0; r < R; ++r) tr[r] = std::min(t + r, T - 1);
    float acc[R][P] = {};
    for (std::int64_t k = 0; k < K; ++k) {
      const float* ak = at + k * V * P;
      const float* xr[R];
      for (int r = 0; r < R; ++r) xr[r] = x + (k * T + tr[r]) * V;
      for (std::int64_t v = 0; v < V; ++v) {
        const float* ar = ak + v * P;
        for (int r = 0; r < R; ++r) {
          const float sc = xr[r][v];
          for (std::int64_t u = 0; u < P; ++u) acc[r][u] += sc * ar[u];
        }
      }
    }
    for (int r = 0; r < R; ++r)
      if (r == 0 || tr[r] > tr[r - 1]) std::memcpy(y + tr[r] * U, acc[r], sizeof(float) * U);
  }
}

// backward_x: ac (U, Q) with ac[u][k*V+v] = a[k,u,v]; per row t: acc[Q] = sum_u dy[t,u] ac[u],
// R rows of dx per pass.
template <int R>
inline __attribute__((always_inline)) void backward_x_body(const float* dy, const float* a, float* dx, std::int64_t K,
                                                           std::int64_t T, std::int64_t V, std::int64_t U, float* ac) {
  std::memset(ac, 0, sizeof(float) * U * Q);
  for (std::int64_t k = 0; k < K; ++k)
    for (std::int64_t u = 0; u < U; ++u) std::memcpy(ac + u * Q + k * V, a + (k * U + u) * V, sizeof(float) * V);
  for (std::int64_t t = 0; t < T; t += R) {
    std::int64_t tr[R];
    for (int r = 0; r < R; ++r) tr[r] = std::min(t + r, T - 1);
    float acc[R][Q] = {};
    for (std::int64_t u = 0; u < U; ++u) {
      const float* ar = ac + u * Q;
      for (int r = 0; r < R; ++r) {
        const float sc = dy[tr[r] * U + u];
        for (std::int64_t j = 0; j < Q; ++j) acc[r][j] += sc * ar[j];
      }
    }
    for (int r = 0; r < R; ++r)
      if (r == 0 || tr[r] > tr[r - 1])
        for (std::int64_t k = 0; k < K; ++k) std::memcpy(dx + (k * T + tr[r]) * V, acc[r] + k * V, sizeof(float) * V);
  }
}

// backward_a: xc (T, Q) with xc[t][k*V+v] = x[k,t,v]; per u: acc[Q] = sum_t dy[t,u] xc[t], R values
// of u per pass.
template <int R>
inline __attribute__((always_inline)) void backward_a_body(const float* dy, const float* x, float* da, std::int64_t K,
                                                           std::int64_t T, std::int64_t V, std::int64_t U, float* xc) {
  std::memset(xc, 0, sizeof(float) * T * Q);
  for (std::int64_t k = 0; k < K; ++k)
    for (std::int64_t t = 0; t < T; ++t) std::memcpy(xc + t * Q + k * V, x + (k * T + t) * V, sizeof(float) * V);
  for (std::int64_t u = 0; u < U; u += R) {
    std::int64_t ur[R];
    for (int r = 0; r < R; ++r) ur[r] = std::min(u + r, U - 1);
    float acc[R][Q] = {};
    for (std::int64_t t = 0; t < T; ++t) {
      const float* xr = xc + t * Q;
      for (int r = 0; r < R; ++r) {
        const float sc = dy[t * U + ur[r]];
        for (std::int64_t j = 0; j < Q; ++j) acc[r][j] += sc * xr[j];
      }
    }
    for (int r = 0; r < R; ++r)
      if (r == 0 || ur[r] > ur[r - 1])
        for (std::int64_t k = 0; k < K; ++k) std::memcpy(da + (k * U + ur[r]) * V, acc[r] + k * V, sizeof(float) * V);
  }
}

// The row blockings, measured on the 2-core AMD EPYC VM (K=3, T=64, V=U=25, GFLOP/s per core,
// forward / backward_x / backward_a): baseline R=1-2 19 / 20 / 25; AVX2 R=4 forward 25.5 (the
// backward kernels spill with R=4 on 16 ymm registers: R=1); AVX-512 R=4 49 / 58 / 41.
using Kernel = void (*)(const float*, const float*, float*, std::int64_t, std::int64_t, std::int64_t, std::int64_t,
                        float*);
struct Kernels {
  Kernel forward, backward_x, backward_a;
};

const Kernels kPlain = {forward_body<2>, backward_x_body<1>, backward_a_body<1>};

#if defined(__x86_64__) && defined(__GNUC__)
#define NE_TOPO_MULTIVERSION 1
// One build of the three kernels for an instruction set: ATTR is its target attribute, RF/RX/RA
// the row blockings of forward / backward_x / backward_a.
#define NE_TOPO_BUILD(NAME, ATTR, RF, RX, RA)                                                              \
  ATTR void forward_##NAME(const float* x, const float* a, float* y, std::int64_t K, std::int64_t T,       \
                           std::int64_t V, std::int64_t U, float* s) {                                    \
    forward_body<RF>(x, a, y, K, T, V, U, s);                                                              \
  }                                                                                                        \
  ATTR void backward_x_##NAME(const float* dy, const float* a, float* dx, std::int64_t K, std::int64_t T,  \
                              std::int64_t V, std::int64_t U, float* s) {                                 \
    backward_x_body<RX>(dy, a, dx, K, T, V, U, s);                                                         \
  }                                                                                                        \
  ATTR void backward_a_##NAME(const float* dy, const float* x, float* da, std::int64_t K, std::int64_t T,  \
                              std::int64_t V, std::int64_t U, float* s) {                                 \
    backward_a_body<RA>(dy, x, da, K, T, V, U, s);                                                         \
  }                                                                                                        \
  const Kernels k_##NAME = {forward_##NAME, backward_x_##NAME, backward_a_##NAME};

NE_TOPO_BUILD(avx2, __attribute__((target("avx2,fma"))), 4, 1, 1)
#if defined(__clang__)
NE_TOPO_BUILD(avx512, __attribute__((target("avx512f,avx512vl,avx512bw,avx512dq,fma"))), 4, 4, 4)
#else
NE_TOPO_BUILD(avx512, __attribute__((target("avx512f,avx512vl,avx512bw,avx512dq,fma,prefer-vector-width=512"))), 4, 4,
              4)
#endif
#undef NE_TOPO_BUILD
#endif

const Kernels* supported(const std::string& isa) {
#ifdef NE_TOPO_MULTIVERSION
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  const bool avx512 = avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
                      __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq");
  if (isa == "avx512") return avx512 ? &k_avx512 : nullptr;
  if (isa == "avx2") return avx2 ? &k_avx2 : nullptr;
#endif
  return isa == "plain" ? &kPlain : nullptr;
}

// The widest build this CPU runs, or the one NE_TOPO_ISA=plain|avx2|avx512 names.
std::atomic<const Kernels*> g_kernels{nullptr};
std::atomic<const char*> g_name{nullptr};

const Kernels& kernels() {
  if (const Kernels* k = g_kernels.load(std::memory_order_acquire)) return *k;
  const char* env = std::getenv("NE_TOPO_ISA");
  if (!(env && use_isa(env))) {
    for (const char* isa : {"avx512", "avx2", "plain"})
      if (use_isa(isa)) break;
  }
  return *g_kernels.load(std::memory_order_acquire);
}

}  // namespace

void parallel_slices(std::int64_t B, int threads, void (*body)(void*, std::int64_t, std::int64_t), void* ctx) {
  if (B <= 0) return;
  const int n = static_cast<int>(std::max<std::int64_t>(1, std::min<std::int64_t>(threads, B)));
#ifdef _OPENMP
  if (n > 1) {
#pragma omp parallel num_threads(n)
    {
      const std::int64_t i = omp_get_thread_num(), m = omp_get_num_threads();
      const std::int64_t chunk = (B + m - 1) / m, b0 = i * chunk, b1 = std::min(B, b0 + chunk);
      if (b0 < b1) body(ctx, b0, b1);
    }
    return;
  }
#endif
  body(ctx, 0, B);
}

bool use_isa(const std::string& isa) {
  static const char* const names[] = {"plain", "avx2", "avx512"};
  for (const char* n : names)
    if (isa == n)
      if (const Kernels* k = supported(isa)) {
        g_name.store(n, std::memory_order_release);
        g_kernels.store(k, std::memory_order_release);
        return true;
      }
  return false;
}

const char* active_isa() {
  kernels();
  return g_name.load(std::memory_order_acquire);
}

std::int64_t scratch_floats(std::int64_t K, std::int64_t T, std::int64_t V, std::int64_t U) {
  return std::max({K * V * P, U * Q, T * Q});
}

void forward(const float* x, const float* a, float* y, std::int64_t K, std::int64_t T, std::int64_t V, std::int64_t U,
             float* s) {
  kernels().forward(x, a, y, K, T, V, U, s);
}

void backward_x(const float* dy, const float* a, float* dx, std::int64_t K, std::int64_t T, std::int64_t V,
                std::int64_t U, float* s) {
  kernels().backward_x(dy, a, dx, K, T, V, U, s);
}

void backward_a(const float* dy, const float* x, float* da, std::int64_t K, std::int64_t T, std::int64_t V,
                std::int64_t U, float* s) {
  kernels().backward_a(dy, x, da, K, T, V, U, s);
}

}  // namespace ne::models::topo
