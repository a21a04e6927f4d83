#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "models/factory.h"
#include "models/moe.h"

using namespace ne;
using namespace ne::models;

namespace {
MoE small_moe(MoeFuse fuse, int width = 8) {
  ModelSpec s;
  s.base_channels = width;
  s.num_classes = 5;
  GateOptions g;
  g.base_channels = width;
  return MoE(std::vector<Classifier>{make_classifier(s), make_classifier(s), make_classifier(s)},
             std::vector<std::string>{"joint", "bone", "motion"}, Gate(g, ntu25_layout()), fuse);
}
}  // namespace

TEST_CASE("gate has the reference size and its weights sum to 1", "[unit][moe]") {
  Gate full(GateOptions{}, ntu25_layout());
  CHECK(count_parameters(*full) == 93247);
  GateOptions o;
  o.base_channels = 8;
  Gate g(o, ntu25_layout());
  auto w = g(torch::randn({4, 9, 12, 25, 2}));
  REQUIRE(w.sizes() == torch::IntArrayRef({4, 3}));
  REQUIRE(torch::allclose(w.sum(1), torch::ones(4)));
  REQUIRE((w >= 0).all().item<bool>());
}

TEST_CASE("frozen experts stay in eval mode and get no gradient, the gate does", "[unit][moe]") {
  torch::manual_seed(2);
  auto moe = small_moe(MoeFuse::logits);
  REQUIRE(moe->experts_frozen());
  moe->train();
  REQUIRE(moe->gate->is_training());
  for (auto& e : moe->experts) REQUIRE_FALSE(e->is_training());
  auto x = [] { return torch::randn({3, 3, 12, 25, 2}); };
  auto out = moe->forward({x(), x(), x()});
  REQUIRE(out.logits.sizes() == torch::IntArrayRef({3, 5}));
  REQUIRE(torch::allclose(out.weights.sum(1), torch::ones(3)));
  torch::nn::functional::cross_entropy(out.logits, torch::tensor({0, 1, 2})).backward();
  for (auto& e : moe->experts)
    for (auto& p : e->parameters()) REQUIRE_FALSE(p.grad().defined());
  REQUIRE(moe->gate->fc->weight.grad().defined());
  REQUIRE(moe->gate->fc->weight.grad().abs().sum().item<double>() > 0);
  // unfrozen: experts follow train() and receive gradients
  moe->set_experts_frozen(false);
  moe->train();
  for (auto& e : moe->experts) REQUIRE(e->is_training());
  auto out2 = moe->forward({x(), x(), x()});
  torch::nn::functional::cross_entropy(out2.logits, torch::tensor({0, 1, 2})).backward();
  REQUIRE(moe->experts[1]->named_parameters()["fc.weight"].grad().defined());
}

TEST_CASE("fuse=logits is the weighted sum of expert logits, fuse=probs the log mixture", "[unit][moe]") {
  auto mode = GENERATE(MoeFuse::logits, MoeFuse::probs);
  torch::manual_seed(3);
  auto moe = small_moe(mode);
  moe->eval();
  torch::NoGradGuard ng;
  // small inputs keep the untrained experts' logits moderate (no softmax underflow)
  auto j = 0.01 * torch::randn({2, 3, 12, 25, 2}), b = 0.01 * torch::randn({2, 3, 12, 25, 2}),
       m = 0.01 * torch::randn({2, 3, 12, 25, 2});
  auto out = moe->forward({j, b, m});
  auto w = moe->gate(torch::cat({j, b, m}, 1));
  torch::Tensor l[3] = {moe->experts[0]->forward(j), moe->experts[1]->forward(b), moe->experts[2]->forward(m)};
  torch::Tensor expect;
  if (mode == MoeFuse::logits)
    expect = w.select(1, 0).unsqueeze(1) * l[0] + w.select(1, 1).unsqueeze(1) * l[1] + w.select(1, 2).unsqueeze(1) * l[2];
  else
    expect = torch::log(w.select(1, 0).unsqueeze(1) * torch::softmax(l[0].to(torch::kDouble), 1) +
                        w.select(1, 1).unsqueeze(1) * torch::softmax(l[1].to(torch::kDouble), 1) +
                        w.select(1, 2).unsqueeze(1) * torch::softmax(l[2].to(torch::kDouble), 1))
                 .to(torch::kFloat);
  INFO("mode " << static_cast<int>(mode) << " got " << out.logits << " expected " << expect);
  REQUIRE(torch::allclose(out.logits, expect, 1e-4, 1e-5));
  CHECK_THROWS(parse_moe_fuse("mean"));
}
