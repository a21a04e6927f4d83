#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "common/skeleton_layout.h"
#include "models/ctrgc.h"
#include "models/graph.h"
#include "models/tcn.h"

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
