#include <torch/torch.h>

#include "models/topo_product.h"

#include <ATen/Parallel.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "models/topo_kernels.h"

namespace ne::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Runs fn(b, scratch) for every b in [0, B), on LibTorch's intra-op thread count, with per-thread
// scratch (topo::parallel_slices: OpenMP from a translation unit compiled with it).
template <class Fn>
void for_each_slice(std::int64_t B, std::int64_t scratch, Fn fn) {
  struct Ctx {
    Fn* fn;
    std::int64_t scratch;
  } ctx{&fn, scratch};
  const int threads = at::in_parallel_region() ? 1 : at::get_num_threads();
  topo::parallel_slices(B, threads, [](void* p, std::int64_t b0, std::int64_t b1) {
    auto* c = static_cast<Ctx*>(p);
    std::vector<float> s(static_cast<std::size_t>(c->scratch));
    for (std::int64_t b = b0; b < b1; ++b) (*c->fn)(b, s.data());
  }, &ctx);
}

struct TopoProductFn : torch::autograd::Function<TopoProductFn> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x_in, const torch::Tensor& a_in) {
    auto x = x_in.contiguous(), a = a_in.contiguous();
    const std::int64_t B = x.size(0), K = x.size(1), T = x.size(2), V = x.size(3), U = a.size(2);
    auto y = torch::empty({B, T, U}, x.options());
    const float* xp = x.data_ptr<float>();
    const float* ap = a.data_ptr<float>();
    float* yp = y.data_ptr<float>();
    for_each_slice(B, topo::scratch_floats(K, T, V, U), [&](std::int64_t b, float* s) {
      topo::forward(xp + b * K * T * V, ap + b * K * U * V, yp + b * T * U, K, T, V, U, s);
    });
    ctx->save_for_backward({x, a});
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    auto saved = ctx->get_saved_variables();
    const auto& x = saved[0];
    const auto& a = saved[1];
    auto dy = grads[0].contiguous();
    const std::int64_t B = x.size(0), K = x.size(1), T = x.size(2), V = x.size(3), U = a.size(2);
    const float* dyp = dy.data_ptr<float>();
    // grad = kernel(dy, other operand) for every slice; sizes of (grad, other) per slice
    auto grad = [&](const torch::Tensor& like, const torch::Tensor& other, std::int64_t g_step, std::int64_t o_step,
                    void (*kernel)(const float*, const float*, float*, std::int64_t, std::int64_t, std::int64_t,
                                   std::int64_t, float*)) {
      auto g = torch::empty_like(like);
      const float* op = other.data_ptr<float>();
      float* gp = g.data_ptr<float>();
      for_each_slice(B, topo::scratch_floats(K, T, V, U), [&](std::int64_t b, float* s) {
        kernel(dyp + b * T * U, op + b * o_step, gp + b * g_step, K, T, V, U, s);
      });
      return g;
    };
    torch::Tensor dx, da;
    if (ctx->needs_input_grad(0)) dx = grad(x, a, K * T * V, K * U * V, topo::backward_x);
    if (ctx->needs_input_grad(1)) da = grad(a, x, K * U * V, K * T * V, topo::backward_a);
    return {dx, da};
  }
};

// NE_TOPO=bmm forces LibTorch's batched matmul (for benchmarks and comparisons)
bool forced_bmm() {
  static const bool yes = [] {
    const char* e = std::getenv("NE_TOPO");
    return e && std::string(e) == "bmm";
  }();
  return yes;
}

bool kernels_apply(const torch::Tensor& x, const torch::Tensor& a) {
  return !forced_bmm() && x.device().is_cpu() && a.device().is_cpu() && x.scalar_type() == torch::kFloat &&
         a.scalar_type() == torch::kFloat && a.size(2) <= topo::kMaxU && x.size(1) * x.size(3) <= topo::kMaxKV;
}

}  // namespace

std::string topo_product_path() { return forced_bmm() ? "bmm" : topo::active_isa(); }

torch::Tensor topo_product_bmm(const torch::Tensor& x, const torch::Tensor& a) {
  torch::Tensor y;
  for (std::int64_t k = 0; k < x.size(1); ++k) {
    auto xk = x.select(1, k), ak = a.select(1, k).transpose(1, 2);
    y = y.defined() ? torch::baddbmm(y, xk, ak) : torch::bmm(xk, ak);
  }
  return y;
}

torch::Tensor topo_product(const torch::Tensor& x, const torch::Tensor& a) {
  TORCH_CHECK(x.dim() == 4 && a.dim() == 4 && x.size(0) == a.size(0) && x.size(1) == a.size(1) &&
                  x.size(3) == a.size(3),
              "topo_product: x (B, K, T, V) and a (B, K, U, V) expected, got ", x.sizes(), " and ", a.sizes());
  if (!kernels_apply(x, a)) return topo_product_bmm(x, a);
  return TopoProductFn::apply(x, a);
}

}  // namespace ne::models
