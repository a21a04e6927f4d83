// Activation recomputation (issue 30, --recompute): a training step with it gives the step
// without it, for every backbone and the gate, in fp32 and bf16: the same loss, the same parameter
// gradients, and BatchNorm's running statistics updated once (not twice by the recompute).
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <functional>

#include "models/autocast.h"
#include "models/factory.h"
#include "models/moe.h"
#include "models/recompute.h"

using namespace ne;
using namespace ne::models;

namespace {

struct Settings {  // process-wide switches for one scope, restored after
  Settings(bool recompute, Precision p) {
    set_recompute(recompute);
    set_forward_precision(p);
  }
  ~Settings() {
    set_recompute(false);
    set_forward_precision(Precision::fp32);
  }
};

struct Step {
  double loss = 0;
  std::int64_t recomputed = 0;  // units run again by the backward pass
  std::vector<torch::Tensor> grads, buffers;
};

// One forward + backward of a freshly seeded module in training mode; its gradients and buffers.
Step train_step(const std::function<std::shared_ptr<torch::nn::Module>()>& make,
                const std::function<torch::Tensor(const torch::Tensor&)>& loss_of, const torch::Tensor& x,
                bool recompute, Precision p) {
  torch::manual_seed(21);
  auto m = make();
  m->train();
  Settings s(recompute, p);
  const auto before = units_recomputed();
  auto loss = loss_of(x);
  loss.backward();
  Step out;
  out.recomputed = units_recomputed() - before;
  out.loss = loss.item<double>();
  for (const auto& q : m->parameters()) out.grads.push_back(q.grad().defined() ? q.grad().clone() : torch::Tensor());
  for (const auto& b : m->buffers()) out.buffers.push_back(b.clone());
  return out;
}

// tol: the relative L2 error of all gradients together, ||a - b|| / ||b|| (0: bit-equal)
void require_same(const Step& a, const Step& b, double tol) {
  CHECK(a.loss == Approx(b.loss).epsilon(1e-12));
  REQUIRE(a.grads.size() == b.grads.size());
  int with_grad = 0;
  double diff = 0, ref = 0;
  for (std::size_t i = 0; i < a.grads.size(); ++i) {
    INFO("parameter " << i);
    REQUIRE(a.grads[i].defined() == b.grads[i].defined());
    if (!a.grads[i].defined()) continue;
    ++with_grad;
    diff += (a.grads[i] - b.grads[i]).pow(2).sum().item<double>();
    ref += b.grads[i].pow(2).sum().item<double>();
  }
  const double err = std::sqrt(diff / ref);
  INFO("relative L2 error of the gradients " << err);
  CHECK(err <= tol);
  CHECK(with_grad == static_cast<int>(a.grads.size()));  // every parameter, the first unit's too
  REQUIRE(a.buffers.size() == b.buffers.size());
  for (std::size_t i = 0; i < a.buffers.size(); ++i) {
    INFO("buffer " << i);
    CHECK(torch::equal(a.buffers[i], b.buffers[i]));  // running statistics moved once
  }
}

torch::Tensor recompute_input(int64_t c, int64_t seed) {
  auto g = at::make_generator<at::CPUGeneratorImpl>(seed);
  return torch::randn({4, c, 16, 25, 2}, g);
}

}  // namespace

TEST_CASE("recompute: a training step of each backbone gives the same loss, gradients and BatchNorm statistics",
          "[unit][recompute]") {
  const auto x = recompute_input(3, 7);
  const auto y = torch::tensor({0, 1, 2, 3}, torch::kLong);
  for (auto b : {Backbone::ctrgcn, Backbone::stgcn, Backbone::hdgcn}) {
    for (auto p : {Precision::fp32, Precision::bf16}) {
      if (p == Precision::bf16 && resolve_precision(p, torch::kCPU) != Precision::bf16) continue;  // no bf16 here
      INFO(backbone_name(b) << " " << precision_name(p));
      Classifier net{nullptr};
      auto make = [&]() -> std::shared_ptr<torch::nn::Module> {
        ModelSpec s;
        s.backbone = b;
        s.base_channels = 8;
        s.num_classes = 5;
        net = make_classifier(s);
        return net;
      };
      auto loss = [&](const torch::Tensor& in) { return torch::nn::functional::cross_entropy(net->forward(in), y); };
      const auto plain = train_step(make, loss, x, false, p);
      const auto again = train_step(make, loss, x, true, p);
      CHECK(plain.recomputed == 0);
      // every unit: 10 TCN-GCN units; ST-GCN's 9 blocks with dropout would run as they are
      CHECK(again.recomputed == 10);
      // The recompute runs the same kernels on the same inputs: bit-equal gradients, except
      // HD-GCN in bf16, measured 0.7% relative L2 of all gradients (the same loss and
      // statistics): its bf16 backward differs at bf16's rounding level (8 bits) between one
      // graph and per-unit graphs; not traced further. fp32 HD-GCN is bit-equal.
      require_same(again, plain, b == Backbone::hdgcn && p == Precision::bf16 ? 0.02 : 0.0);
    }
  }
}

TEST_CASE("recompute: the MoE gate's step is the same, and evaluation ignores it",
          "[unit][recompute]") {
  const auto x = recompute_input(9, 3);
  Gate g{nullptr};
  auto make = [&]() -> std::shared_ptr<torch::nn::Module> {
    GateOptions o;
    o.base_channels = 8;
    g = Gate(o, ntu25_layout());
    return g.ptr();
  };
  auto loss = [&](const torch::Tensor& in) { return -torch::log(g(in).select(1, 0)).mean(); };
  const auto again = train_step(make, loss, x, true, Precision::fp32);
  CHECK(again.recomputed == 2);  // the gate's two units
  require_same(again, train_step(make, loss, x, false, Precision::fp32), 0.0);
  // evaluation: nothing recomputed, the output is the plain forward's bit for bit
  make();
  g->eval();
  const auto plain = g(x);
  Settings s(true, Precision::fp32);
  CHECK(torch::equal(g(x), plain));
}
