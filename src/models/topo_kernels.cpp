#include "models/topo_kernels.h"

#include <algorithm>
#include <cstring>

namespace ne::models::topo {

namespace {

constexpr std::int64_t P = kMaxU;   // padded U
constexpr std::int64_t Q = kMaxKV;  // padded K*V

// forward: at (K*V, P) = a transposed and zero padded; two rows of y per pass so every
// element of `at` loaded is used twice.
inline __attribute__((always_inline)) void forward_body(const float* x, const float* a, float* y, std::int64_t K,
                                                        std::int64_t T, std::int64_t V, std::int64_t U, float* at) {
  std::memset(at, 0, sizeof(float) * K * V * P);
  for (std::int64_t k = 0; k < K; ++k)
    for (std::int64_t u = 0; u < U; ++u)
      for (std::int64_t v = 0; v < V; ++v) at[(k * V + v) * P + u] = a[(k * U + u) * V + v];
  for (std::int64_t t = 0; t < T; t += 2) {
    // rows t and t + 1 (an odd T's last pass reads row t twice and stores it once)
    const std::int64_t t1 = std::min(t + 1, T - 1);
    float acc0[P] = {0}, acc1[P] = {0};
    for (std::int64_t k = 0; k < K; ++k) {
      const float* x0 = x + (k * T + t) * V;
      const float* x1 = x + (k * T + t1) * V;
      const float* ak = at + k * V * P;
      for (std::int64_t v = 0; v < V; ++v) {
        const float s0 = x0[v], s1 = x1[v];
        const float* ar = ak + v * P;
        for (std::int64_t u = 0; u < P; ++u) {
          acc0[u] += s0 * ar[u];
          acc1[u] += s1 * ar[u];
        }
      }
    }
    std::memcpy(y + t * U, acc0, sizeof(float) * U);
    if (t1 > t) std::memcpy(y + t1 * U, acc1, sizeof(float) * U);
  }
}

// backward_x: ac (U, Q) with ac[u][k*V+v] = a[k,u,v]; per row t: acc[Q] = sum_u dy[t,u] ac[u].
inline __attribute__((always_inline)) void backward_x_body(const float* dy, const float* a, float* dx, std::int64_t K,
                                                           std::int64_t T, std::int64_t V, std::int64_t U, float* ac) {
  std::memset(ac, 0, sizeof(float) * U * Q);
  for (std::int64_t k = 0; k < K; ++k)
    for (std::int64_t u = 0; u < U; ++u) std::memcpy(ac + u * Q + k * V, a + (k * U + u) * V, sizeof(float) * V);
  for (std::int64_t t = 0; t < T; ++t) {
    float acc[Q] = {0};
    const float* g = dy + t * U;
    for (std::int64_t u = 0; u < U; ++u) {
      const float s = g[u];
      const float* ar = ac + u * Q;
      for (std::int64_t j = 0; j < Q; ++j) acc[j] += s * ar[j];
    }
    for (std::int64_t k = 0; k < K; ++k) std::memcpy(dx + (k * T + t) * V, acc + k * V, sizeof(float) * V);
  }
}

// backward_a: xc (T, Q) with xc[t][k*V+v] = x[k,t,v]; per u: acc[Q] = sum_t dy[t,u] xc[t]
// (one row at a time: Q accumulators already fill most of the vector registers).
inline __attribute__((always_inline)) void backward_a_body(const float* dy, const float* x, float* da, std::int64_t K,
                                                           std::int64_t T, std::int64_t V, std::int64_t U, float* xc) {
  std::memset(xc, 0, sizeof(float) * T * Q);
  for (std::int64_t k = 0; k < K; ++k)
    for (std::int64_t t = 0; t < T; ++t) std::memcpy(xc + t * Q + k * V, x + (k * T + t) * V, sizeof(float) * V);
  for (std::int64_t u = 0; u < U; ++u) {
    float acc[Q] = {0};
    for (std::int64_t t = 0; t < T; ++t) {
      const float s = dy[t * U + u];
      const float* xr = xc + t * Q;
      for (std::int64_t j = 0; j < Q; ++j) acc[j] += s * xr[j];
    }
    for (std::int64_t k = 0; k < K; ++k) std::memcpy(da + (k * U + u) * V, acc + k * V, sizeof(float) * V);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
#define NE_TOPO_MULTIVERSION 1
__attribute__((target("avx2,fma"))) void forward_avx2(const float* x, const float* a, float* y, std::int64_t K,
                                                      std::int64_t T, std::int64_t V, std::int64_t U, float* s) {
  forward_body(x, a, y, K, T, V, U, s);
}
__attribute__((target("avx2,fma"))) void backward_x_avx2(const float* dy, const float* a, float* dx, std::int64_t K,
                                                         std::int64_t T, std::int64_t V, std::int64_t U, float* s) {
  backward_x_body(dy, a, dx, K, T, V, U, s);
}
__attribute__((target("avx2,fma"))) void backward_a_avx2(const float* dy, const float* x, float* da, std::int64_t K,
                                                         std::int64_t T, std::int64_t V, std::int64_t U, float* s) {
  backward_a_body(dy, x, da, K, T, V, U, s);
}
bool has_avx2() {
  static const bool yes = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return yes;
}
#endif

}  // namespace

std::int64_t scratch_floats(std::int64_t K, std::int64_t T, std::int64_t V, std::int64_t U) {
  return std::max({K * V * P, U * Q, T * Q});
}

namespace {
// The AVX2/FMA clone where the CPU has it, else the baseline build.
template <class Fast, class Plain, class... Args>
void dispatch([[maybe_unused]] Fast fast, Plain plain, Args... args) {
#ifdef NE_TOPO_MULTIVERSION
  if (has_avx2()) return fast(args...);
#endif
  plain(args...);
}
}  // namespace

#ifndef NE_TOPO_MULTIVERSION
#define forward_avx2 forward_body
#define backward_x_avx2 backward_x_body
#define backward_a_avx2 backward_a_body
#endif

void forward(const float* x, const float* a, float* y, std::int64_t K, std::int64_t T, std::int64_t V, std::int64_t U,
             float* s) {
  dispatch(forward_avx2, forward_body, x, a, y, K, T, V, U, s);
}

void backward_x(const float* dy, const float* a, float* dx, std::int64_t K, std::int64_t T, std::int64_t V,
                std::int64_t U, float* s) {
  dispatch(backward_x_avx2, backward_x_body, dy, a, dx, K, T, V, U, s);
}

void backward_a(const float* dy, const float* x, float* da, std::int64_t K, std::int64_t T, std::int64_t V,
                std::int64_t U, float* s) {
  dispatch(backward_a_avx2, backward_a_body, dy, x, da, K, T, V, U, s);
}

}  // namespace ne::models::topo
