#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "common/skeleton_layout.h"
#include "models/ctrgc.h"
#include "models/graph.h"
#include "models/tcn.h"
#include "models/topo_kernels.h"
#include "models/topo_product.h"

#include <map>

using namespace ne;
using namespace ne::models;

// The fused forward paths (one conv for the MSTCN entries, channel means before conv1/conv2,
// accumulated topology products, BN folding in eval) must equal the Python evaluation order.
TEST_CASE("unit_gcn fused forward equals the reference CTRGC form (train and eval)", "[unit][models]") {
  auto train = GENERATE(true, false);
  auto in = GENERATE(3, 16);
  torch::manual_seed(3);
  UnitGcn g(in, 16, ctrgcn_graph(ntu25_layout()));
  {
    torch::NoGradGuard ng;
    g->alpha.fill_(0.7);
    g->bn->weight.fill_(0.9);
    g->bn->running_mean.uniform_(-0.5, 0.5);
    g->bn->running_var.uniform_(0.5, 2.0);
  }
  g->train(train);
  auto x = torch::randn({4, in, 10, 25});
  auto ref = g->forward_reference(x);
  auto fast = g->forward(x);
  REQUIRE(fast.sizes() == ref.sizes());
  REQUIRE(torch::allclose(fast, ref, 1e-4, 1e-5));
}

TEST_CASE("MSTCN fused forward equals the per-branch reference (stride 1 and 2, train and eval)", "[unit][models]") {
  auto train = GENERATE(true, false);
  auto stride = GENERATE(1, 2);
  auto sep = GENERATE(false, true);
  torch::manual_seed(4);
  MsTcn m(16, stride, sep);
  {
    torch::NoGradGuard ng;
    for (auto& b : m->named_buffers())
      if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.3, 0.3);
      else if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
    for (auto& p : m->named_parameters())
      if (p.key().find("bias") != std::string::npos) p.value().uniform_(-0.2, 0.2);
  }
  m->train(train);
  auto x = torch::randn({3, 16, 12, 25});
  auto ref = m->forward_reference(x);
  auto fast = m->forward(x);
  REQUIRE(fast.sizes() == torch::IntArrayRef({3, 16, 12 / stride, 25}));
  REQUIRE(torch::allclose(fast, ref, 1e-4, 1e-5));
}

TEST_CASE("topo_product kernels equal bmm: values and both gradients", "[unit][models]") {
  // (K, T, V, U): NTU-25, NW-UCLA-20, odd T, a tiny graph, and one beyond the kernels (fallback)
  auto dims = GENERATE(std::vector<int64_t>{3, 10, 25, 25}, std::vector<int64_t>{3, 7, 20, 20},
                       std::vector<int64_t>{1, 5, 4, 4}, std::vector<int64_t>{3, 6, 40, 40});
  torch::manual_seed(11);
  const int64_t B = 13, K = dims[0], T = dims[1], V = dims[2], U = dims[3];
  auto x = torch::randn({B, K, T, V}).requires_grad_(), a = torch::randn({B, K, U, V}).requires_grad_();
  auto x2 = x.detach().clone().requires_grad_(), a2 = a.detach().clone().requires_grad_();
  auto y = topo_product(x, a);
  auto ref = topo_product_bmm(x2, a2);
  REQUIRE(y.sizes() == torch::IntArrayRef({B, T, U}));
  REQUIRE(torch::allclose(y, ref, 1e-5, 1e-5));
  auto w = torch::randn_like(ref);
  (y * w).sum().backward();
  (ref * w).sum().backward();
  REQUIRE(torch::allclose(x.grad(), x2.grad(), 1e-5, 1e-5));
  REQUIRE(torch::allclose(a.grad(), a2.grad(), 1e-5, 1e-5));
  // explicit value: y[0, t, u] = sum_k sum_v x[0, k, t, v] a[0, k, u, v]
  auto e = torch::einsum("ktv,kuv->tu", {x[0], a[0]});
  REQUIRE(torch::allclose(y[0], e, 1e-5, 1e-5));
}

TEST_CASE("topology kernels: the AVX2 and AVX-512 builds are bit-identical, the baseline build agrees", "[unit][models]") {
  // T = 64 and 17 (not a multiple of the row blocking), U = V = 25 and 20, K = 3
  auto dims = GENERATE(std::vector<int64_t>{3, 64, 25, 25}, std::vector<int64_t>{3, 17, 20, 20},
                       std::vector<int64_t>{2, 5, 7, 7});
  const int64_t K = dims[0], T = dims[1], V = dims[2], U = dims[3];
  torch::manual_seed(5);
  auto x = torch::randn({K, T, V}), a = torch::randn({K, U, V}), dy = torch::randn({T, U});
  std::vector<float> scratch(topo::scratch_floats(K, T, V, U));
  const std::string before = topo::active_isa();
  auto run = [&] {
    auto y = torch::empty({T, U}), dx = torch::empty({K, T, V}), da = torch::empty({K, U, V});
    topo::forward(x.data_ptr<float>(), a.data_ptr<float>(), y.data_ptr<float>(), K, T, V, U, scratch.data());
    topo::backward_x(dy.data_ptr<float>(), a.data_ptr<float>(), dx.data_ptr<float>(), K, T, V, U, scratch.data());
    topo::backward_a(dy.data_ptr<float>(), x.data_ptr<float>(), da.data_ptr<float>(), K, T, V, U, scratch.data());
    return std::vector<torch::Tensor>{y, dx, da};
  };
  REQUIRE(topo::use_isa("plain"));
  REQUIRE(std::string(topo::active_isa()) == "plain");
  auto ref = run();
  REQUIRE(torch::allclose(ref[0], torch::einsum("ktv,kuv->tu", {x, a}), 1e-5, 1e-5));
  REQUIRE(torch::allclose(ref[1], torch::einsum("tu,kuv->ktv", {dy, a}), 1e-5, 1e-5));
  REQUIRE(torch::allclose(ref[2], torch::einsum("tu,ktv->kuv", {dy, x}), 1e-5, 1e-5));
  // The vector builds use FMA (one rounding per multiply-add), the baseline rounds the product
  // first: close, not equal. Between the two FMA builds the summation order is the same whatever
  // the row blocking, so they must agree bit for bit.
  std::vector<torch::Tensor> fma;
  for (const char* isa : {"avx2", "avx512"}) {
    if (!topo::use_isa(isa)) {
      WARN("this CPU/compiler has no " << isa << " build: not compared");
      continue;
    }
    auto got = run();
    for (int i = 0; i < 3; ++i) REQUIRE(torch::allclose(got[i], ref[i], 1e-5, 1e-5));
    if (fma.empty()) fma = got;
    else
      for (int i = 0; i < 3; ++i) REQUIRE(torch::equal(got[i], fma[i]));
  }
  REQUIRE_FALSE(topo::use_isa("sse9"));
  REQUIRE(topo::use_isa(before));
}

TEST_CASE("unit_gcn fused form gives the reference form's parameter gradients", "[unit][models]") {
  torch::manual_seed(5);
  UnitGcn g(16, 16, ctrgcn_graph(ntu25_layout()));
  {
    torch::NoGradGuard ng;
    g->alpha.fill_(0.7);
    g->bn->weight.fill_(0.9);
  }
  g->train(true);
  auto x = torch::randn({3, 16, 8, 25});
  auto w = torch::randn({3, 16, 8, 25});
  (g->forward_reference(x) * w).sum().backward();
  std::map<std::string, torch::Tensor> ref;
  for (auto& p : g->named_parameters()) ref[p.key()] = p.value().grad().clone(), p.value().mutable_grad().zero_();
  (g->forward(x) * w).sum().backward();
  for (auto& p : g->named_parameters()) {
    INFO(p.key());
    REQUIRE(torch::allclose(p.value().grad(), ref[p.key()], 1e-4, 1e-5));
  }
}
