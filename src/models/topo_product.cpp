#include <torch/torch.h>

#include "models/topo_product.h"

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "models/autocast.h"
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

// An operand of the kernels: fp32, or bf16 (autocast) read slice by slice into fp32 scratch, so
// that a bf16 activation is neither cast nor stored in fp32 as a whole (the kernels compute in fp32).
struct Operand {
  const float* f = nullptr;
  const c10::BFloat16* h = nullptr;
  explicit Operand(const torch::Tensor& t) {
    if (t.scalar_type() == torch::kBFloat16)
      h = t.data_ptr<c10::BFloat16>();
    else
      f = t.data_ptr<float>();
  }
  // the n values from offset off, as floats (buf: room for n floats, used for bf16)
  const float* slice(std::int64_t off, std::int64_t n, float* buf) const {
    if (f) return f + off;
    for (std::int64_t i = 0; i < n; ++i) buf[i] = static_cast<float>(h[off + i]);
    return buf;
  }
};

struct TopoProductFn : torch::autograd::Function<TopoProductFn> {
  // x, a: fp32 or bf16 each; y: fp32
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x_in, const torch::Tensor& a_in) {
    auto x = x_in.contiguous(), a = a_in.contiguous();
    const std::int64_t B = x.size(0), K = x.size(1), T = x.size(2), V = x.size(3), U = a.size(2);
    auto y = torch::empty({B, T, U}, a.options().dtype(torch::kFloat));
    const Operand xo(x), ao(a);
    float* yp = y.data_ptr<float>();
    const std::int64_t ks = topo::scratch_floats(K, T, V, U), xs = K * T * V, as = K * U * V;
    for_each_slice(B, ks + xs + as, [&](std::int64_t b, float* s) {
      topo::forward(xo.slice(b * xs, xs, s + ks), ao.slice(b * as, as, s + ks + xs), yp + b * T * U, K, T, V, U, s);
    });
    ctx->save_for_backward({x, a});
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    auto saved = ctx->get_saved_variables();
    const auto& x = saved[0];
    const auto& a = saved[1];
    auto dy = grads[0].to(torch::kFloat).contiguous();
    const std::int64_t B = x.size(0), K = x.size(1), T = x.size(2), V = x.size(3), U = a.size(2);
    const float* dyp = dy.data_ptr<float>();
    const std::int64_t ks = topo::scratch_floats(K, T, V, U);
    // grad = kernel(dy, other operand) for every slice, in fp32; sizes of (grad, other) per slice
    auto grad = [&](const torch::Tensor& like, const torch::Tensor& other, std::int64_t g_step, std::int64_t o_step,
                    void (*kernel)(const float*, const float*, float*, std::int64_t, std::int64_t, std::int64_t,
                                   std::int64_t, float*)) {
      auto g = torch::empty(like.sizes(), like.options().dtype(torch::kFloat));
      const Operand oo(other);
      float* gp = g.data_ptr<float>();
      for_each_slice(B, ks + o_step, [&](std::int64_t b, float* s) {
        kernel(dyp + b * T * U, oo.slice(b * o_step, o_step, s + ks), gp + b * g_step, K, T, V, U, s);
      });
      return g.to(like.scalar_type());  // a bf16 x gets a bf16 gradient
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

// fp32, or a lower precision that autocast hands us (bf16, fp16): the kernels still compute in
// fp32 (a bf16 x is read slice by slice, fp16 cast first), since LibTorch 1.13's CPU bf16 bmm
// loop is slower even in the forward, and its backward through select() zero-fills a full-size
// gradient per subset (docs/perf.md, issue 30)
bool kernels_apply(const torch::Tensor& x, const torch::Tensor& a) {
  auto ok = [](const torch::Tensor& t) {
    const auto s = t.scalar_type();
    return t.device().is_cpu() && (s == torch::kFloat || s == torch::kBFloat16 || s == torch::kHalf);
  };
  return !forced_bmm() && ok(x) && ok(a) && a.size(2) <= topo::kMaxU && x.size(1) * x.size(3) <= topo::kMaxKV;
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
  // fp32 out (the following BatchNorm then runs in fp32 too). A bf16 x is read as it is and the
  // topologies go bf16 with it: both are saved for backward in bf16, the largest tensors of a
  // CTR-GCN training step (a: N*C*K*V*V, x: N*C*K*T*V)
  const bool bf16 = x.scalar_type() == torch::kBFloat16;
  auto xf = bf16 ? x : to_fp32(x), af = bf16 ? a.to(torch::kBFloat16) : to_fp32(a);
  RECORD_FUNCTION("ne::topo_product", std::vector<c10::IValue>());  // a row of its own in bench --profile
  return TopoProductFn::apply(xf, af);
}

}  // namespace ne::models
