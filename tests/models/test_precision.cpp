// Mixed precision (issue 30): bf16 autocast forwards agree with fp32 within a stated tolerance for
// every backbone and the gate, a bf16 training step updates fp32 weights, checkpoints cross
// precisions both ways, the autocast scope restores the state it found, and bf16 falls back to
// fp32 where the CPU lacks it (forced with NE_FORCE_NO_BF16=1).
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/autocast_mode.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "common/error.h"
#include "models/autocast.h"
#include "models/checkpoint_io.h"
#include "models/factory.h"
#include "models/grad_error.h"
#include "models/moe.h"
#include "models/topo_product.h"
#include "test_util.h"

using namespace ne;
using namespace ne::models;

namespace {
// Tolerance of a bf16 forward against fp32: bf16 keeps 8 significant bits (relative rounding
// 2^-9 = 0.002 per value); through ~10 layers of convolutions and graph products the logits'
// relative L2 error stays below 2% (measured 0.27-0.88% at width 16, T 16, eval and train mode).
// Above 1e-5 proves autocast was in force (an fp32 forward repeats to ~1e-7).
constexpr double kBf16RelTol = 0.02;
constexpr double kInForce = 1e-5;

double rel_l2(const torch::Tensor& a, const torch::Tensor& ref) {
  return (a - ref).norm().item<double>() / ref.norm().item<double>();
}

// sets the process's forward precision for one scope, restoring fp32 after
struct WithPrecision {
  explicit WithPrecision(Precision p) { set_forward_precision(p); }
  ~WithPrecision() { set_forward_precision(Precision::fp32); }
};

ModelSpec small_spec(Backbone b) {
  ModelSpec s;
  s.backbone = b;
  s.base_channels = 16;
  s.num_classes = 7;
  return s;
}

torch::Tensor seeded_input(int64_t n, int64_t c, int64_t seed) {
  auto g = at::make_generator<at::CPUGeneratorImpl>(seed);
  return torch::randn({n, c, 16, 25, 2}, g);
}
}  // namespace

TEST_CASE("bf16 forward of each backbone agrees with fp32 within 2% (relative L2 of the logits)", "[unit][precision]") {
  for (auto b : {Backbone::ctrgcn, Backbone::stgcn, Backbone::hdgcn}) {
    INFO("backbone " << backbone_name(b));
    torch::manual_seed(11);
    auto spec = small_spec(b);
    auto net = make_classifier(spec);
    auto x = seeded_input(4, 3, 5);
    for (bool train : {false, true}) {
      INFO((train ? "train" : "eval") << " mode");
      net->train(train);
      torch::NoGradGuard ng;
      auto y32 = net->forward(x);
      torch::Tensor y16, f16;
      {
        WithPrecision p(Precision::bf16);
        y16 = net->forward(x);
        f16 = net->forward_features(x);
      }
      REQUIRE(y16.scalar_type() == torch::kFloat);  // logits and embeddings come back fp32
      REQUIRE(f16.scalar_type() == torch::kFloat);
      const double e = rel_l2(y16, y32);
      INFO("relative L2 error " << e);
      CHECK(e < kBf16RelTol);
      CHECK(e > kInForce);
      CHECK(rel_l2(f16, net->forward_features(x)) < kBf16RelTol);
    }
  }
}

TEST_CASE("bf16 gate weights agree with fp32 within 0.02 and sum to 1 in fp32", "[unit][precision]") {
  torch::manual_seed(3);
  GateOptions o;
  o.base_channels = 16;
  Gate g(o, ntu25_layout());
  g->eval();
  torch::NoGradGuard ng;
  auto x = seeded_input(6, 9, 8);
  auto w32 = g(x);
  torch::Tensor w16;
  {
    WithPrecision p(Precision::bf16);
    w16 = g(x);
  }
  REQUIRE(w16.scalar_type() == torch::kFloat);
  CHECK((w16 - w32).abs().max().item<double>() < 0.02);
  CHECK(torch::allclose(w16.sum(1), torch::ones(6), 0, 1e-6));
}

TEST_CASE("a bf16 training step moves the weights fp32 moves, by the same step within 50%, and they stay fp32",
          "[unit][precision]") {
  auto x = seeded_input(4, 3, 9);
  auto y = torch::tensor({0, 1, 2, 3}, torch::kLong);
  // one SGD step from the same initial weights in `p`: each parameter's change
  auto step = [&](Precision p) {
    torch::manual_seed(4);
    auto net = make_classifier(small_spec(Backbone::ctrgcn));
    net->train();
    std::vector<torch::Tensor> before;
    for (auto& q : net->parameters()) before.push_back(q.detach().clone());
    torch::optim::SGD opt(net->parameters(), torch::optim::SGDOptions(0.1).momentum(0.9));
    {
      WithPrecision wp(p);
      auto logits = net->forward(x);
      REQUIRE(logits.scalar_type() == torch::kFloat);
      auto loss = torch::nn::functional::cross_entropy(logits, y);
      REQUIRE(loss.scalar_type() == torch::kFloat);
      opt.zero_grad();
      loss.backward();
      opt.step();
    }
    REQUIRE_FALSE(at::autocast::is_cpu_enabled());  // the forward's scope closed
    std::vector<torch::Tensor> delta;
    std::size_t i = 0;
    for (auto& q : net->parameters()) {
      REQUIRE(q.scalar_type() == torch::kFloat);  // master weights
      if (q.grad().defined()) REQUIRE(q.grad().scalar_type() == torch::kFloat);
      delta.push_back((q.detach() - before[i++]).flatten());
    }
    for (auto& b : net->buffers()) REQUIRE((b.scalar_type() == torch::kFloat || b.scalar_type() == torch::kLong));
    return delta;
  };
  const auto d16 = step(Precision::bf16), d32 = step(Precision::fp32);
  REQUIRE(d16.size() == d32.size());
  int moved16 = 0, moved32 = 0;
  for (std::size_t i = 0; i < d16.size(); ++i) {
    moved16 += d16[i].abs().max().item<double>() > 0;
    moved32 += d32[i].abs().max().item<double>() > 0;
  }
  // CTR-GCN's conv1/conv2/conv4 get no gradient while alpha is 0 (its initial value), in either precision
  CHECK(moved32 > static_cast<int>(d32.size()) / 2);
  CHECK(moved16 == moved32);
  const double e = rel_l2(torch::cat(d16), torch::cat(d32));
  INFO("relative L2 difference of the updates " << e);
  // measured 0.34-0.36 (width 16, batch 4, train-mode BatchNorm): the gradients of a random network
  // are sums that nearly cancel, and bf16's 8-bit activations and output gradients carry that into
  // every layer's weight gradient; the update still points the same way (cosine > 0.9). PyTorch's
  // own autocast on the official CTR-GCN (width 64, the same batch shape) differs by 0.55 (cosine 0.88).
  CHECK(e < 0.5);
  const auto a = torch::cat(d16), b = torch::cat(d32);
  CHECK((a * b).sum().item<double>() / (a.norm() * b.norm()).item<double>() > 0.9);
  CHECK(e > kInForce);
}

TEST_CASE("checkpoints cross precisions: bf16-trained loads in fp32 exactly, fp32 runs in bf16", "[unit][precision]") {
  const auto& dir = test::process_dir("ne-precision");
  auto spec = small_spec(Backbone::ctrgcn);
  torch::manual_seed(5);
  auto net = make_classifier(spec);
  auto x = seeded_input(3, 3, 10);
  {  // one bf16 step, then save
    WithPrecision p(Precision::bf16);
    net->train();
    torch::optim::SGD opt(net->parameters(), torch::optim::SGDOptions(0.05));
    auto loss = torch::nn::functional::cross_entropy(net->forward(x), torch::tensor({1, 2, 3}, torch::kLong));
    loss.backward();
    opt.step();
  }
  net->eval();
  save_classifier(dir / "bf16.pt", spec, *net);
  auto [spec2, loaded] = load_classifier(dir / "bf16.pt", torch::kCPU);
  loaded->eval();
  torch::NoGradGuard ng;
  for (auto& p : loaded->parameters()) REQUIRE(p.scalar_type() == torch::kFloat);
  const auto y32 = net->forward(x);
  CHECK(torch::equal(loaded->forward(x), y32));  // fp32 forward of the loaded weights: identical
  torch::Tensor y16;
  {
    WithPrecision p(Precision::bf16);
    y16 = loaded->forward(x);
  }
  CHECK(rel_l2(y16, y32) < kBf16RelTol);
}

TEST_CASE("autocast scope: fp32 does nothing, bf16 nests and restores the state it found", "[unit][precision]") {
  REQUIRE_FALSE(at::autocast::is_cpu_enabled());
  {
    AutocastScope off(Precision::fp32, c10::DeviceType::CPU);
    CHECK_FALSE(off.active());
    CHECK_FALSE(at::autocast::is_cpu_enabled());
  }
  {
    AutocastScope outer(Precision::bf16, c10::DeviceType::CPU);
    CHECK(at::autocast::is_cpu_enabled());
    CHECK(at::autocast::get_autocast_cpu_dtype() == at::kBFloat16);
    {
      AutocastScope inner(Precision::bf16, c10::DeviceType::CPU);
      auto y = torch::mm(torch::ones({2, 2}), torch::ones({2, 2}));
      CHECK(y.scalar_type() == torch::kBFloat16);  // mm is on autocast's lower-precision list
    }
    CHECK(at::autocast::is_cpu_enabled());  // the inner scope restored the outer's state
  }
  CHECK_FALSE(at::autocast::is_cpu_enabled());
  CHECK_THROWS_AS(AutocastScope(Precision::fp16, c10::DeviceType::CPU), ConfigError);
}

TEST_CASE("bf16 falls back to fp32 on a CPU without it (NE_FORCE_NO_BF16=1), and fp16 is CUDA only", "[unit][precision]") {
  const bool native = cpu_has_bf16();
  CHECK(resolve_precision(Precision::bf16, torch::kCPU) == (native ? Precision::bf16 : Precision::fp32));
  ::setenv("NE_FORCE_NO_BF16", "1", 1);
  CHECK_FALSE(cpu_has_bf16());
  CHECK(resolve_precision(Precision::bf16, torch::kCPU) == Precision::fp32);
  CHECK(apply_precision(Precision::bf16, torch::kCPU) == Precision::fp32);
  CHECK(forward_precision() == Precision::fp32);
  ::unsetenv("NE_FORCE_NO_BF16");
  CHECK(cpu_has_bf16() == native);
  CHECK(resolve_precision(Precision::fp32, torch::kCPU) == Precision::fp32);
  CHECK_THROWS_AS(resolve_precision(Precision::fp16, torch::kCPU), ConfigError);
  CHECK(parse_precision("bf16") == Precision::bf16);
  CHECK_THROWS_WITH(parse_precision("bf8"), Catch::Contains("valid: fp32, bf16, fp16"));
  set_forward_precision(Precision::fp32);
}

TEST_CASE("topology product of a bf16 x: the fp32 kernels' values and gradients (bf16-rounded), bf16 for x",
          "[unit][precision]") {
  auto g = at::make_generator<at::CPUGeneratorImpl>(21);
  auto x16 = torch::randn({6, 3, 10, 25}, g).to(torch::kBFloat16).requires_grad_();
  // fp32 topologies that bf16 holds exactly (the product rounds them to bf16 with a bf16 x)
  auto a = torch::randn({6, 3, 25, 25}, g).to(torch::kBFloat16).to(torch::kFloat).requires_grad_();
  auto x32 = x16.detach().to(torch::kFloat).requires_grad_();  // the same values, exactly
  auto y16 = topo_product(x16, a);
  REQUIRE(y16.scalar_type() == torch::kFloat);
  auto a2 = a.detach().clone().requires_grad_();
  auto y32 = topo_product(x32, a2);
  CHECK(torch::equal(y16, y32));  // same kernels, same values, same summation order
  auto dy = torch::randn(y32.sizes(), g);
  (y16 * dy).sum().backward();
  (y32 * dy).sum().backward();
  REQUIRE(x16.grad().scalar_type() == torch::kBFloat16);
  REQUIRE(a.grad().scalar_type() == torch::kFloat);
  CHECK(torch::equal(a.grad(), a2.grad().to(torch::kBFloat16).to(torch::kFloat)));
  CHECK(torch::equal(x16.grad(), x32.grad().to(torch::kBFloat16)));
}

TEST_CASE("grad error: fp32 against itself is exact, bf16 is off by its rounding, groups drop the layer index",
          "[unit][precision]") {
  CHECK(grad_group("l3.gcn1.convs.0.conv1.weight") == "gcn1.convs.conv1.weight");
  CHECK(grad_group("l10.tcn1.branches.1.0.bias") == "tcn1.branches.bias");
  CHECK(grad_group("fc.weight") == "fc.weight");
  CHECK(grad_group("layer.x") == "layer.x");  // "l" and letters: no layer index
  torch::manual_seed(1);
  auto net = make_classifier(small_spec(Backbone::ctrgcn));
  {  // as after training: the graph units' BatchNorms start at 1e-6 (CTR-GCN's init), which scales
     // every gradient through them down to where bf16's rounding of them is all there is
    torch::NoGradGuard ng;
    for (auto& kv : net->named_parameters())
      if (kv.key().find("gcn1.bn.weight") != std::string::npos) kv.value().fill_(1.0);
  }
  const auto x = seeded_input(4, 3, 5);
  const auto y = torch::tensor(std::vector<std::int64_t>{0, 1, 2, 3});
  const auto before = net->parameters()[0].clone();
  const auto same = grad_error(net, x, y, Precision::fp32);
  CHECK(same.all_rel_error < 1e-6);
  CHECK(same.logits_rel_error < 1e-6);
  CHECK(same.loss_p == Approx(same.loss_fp32));
  REQUIRE_FALSE(same.groups.empty());
  CHECK(same.excluded > 0);  // the temporal convolutions' biases before their BatchNorms
  for (const auto& g : same.groups) CHECK(g.fp32_norm >= 0);
  const auto low = grad_error(net, x, y, Precision::bf16);
  if (low.precision == Precision::bf16) {
    // in force, and finite. How large it is depends on the state: here (random weights and input,
    // 4 samples) 0.51, and PyTorch's autocast on the official model in the same state 0.50; on
    // trained weights and a real NW-UCLA batch 0.049 against PyTorch's 0.051 (docs/perf.md)
    CHECK(low.all_rel_error > 1e-4);
    CHECK(std::isfinite(low.all_rel_error));
    CHECK(low.logits_rel_error < kBf16RelTol);
    // the classifier's gradient (pooled features x the softmax residual) carries only the forward's
    // rounding: within the logits' tolerance
    const auto fc = std::find_if(low.groups.begin(), low.groups.end(), [](const auto& g) { return g.name == "fc.weight"; });
    REQUIRE(fc != low.groups.end());
    CHECK(fc->rel_error < kBf16RelTol);
    CHECK_FALSE(fc->zero);
  } else {  // a CPU without bf16: the fp32 fallback
    CHECK(low.all_rel_error < 1e-6);
  }
  CHECK(forward_precision() == Precision::fp32);          // restored
  CHECK(torch::equal(net->parameters()[0], before));       // no step taken
  CHECK_THROWS_AS(grad_error(net, x, y.narrow(0, 0, 3), Precision::bf16), ConfigError);
}
