#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "common/skeleton_layout.h"
#include "models/factory.h"
#include "models/state_dict.h"

using namespace ne;
using namespace ne::models;

namespace {
SkeletonLayout generic7() {
  // A small made-up graph: a chain 0-1-2-3 with a branch 1-4-5 and 2-6; centre 1.
  SkeletonLayout l;
  l.name = "generic7";
  l.num_joints = 7;
  l.center = 1;
  l.inward = {{0, 1}, {2, 1}, {3, 2}, {4, 1}, {5, 4}, {6, 2}};
  l.bone_pairs = SkeletonLayout::bones_from_edges(7, 1, l.inward);
  return l;
}
ModelSpec spec(const std::string& b, SkeletonLayout l, int persons, int width, int classes = 5) {
  ModelSpec s;
  s.backbone = parse_backbone(b);
  s.layout = std::move(l);
  s.persons = persons;
  s.base_channels = width;
  s.num_classes = classes;
  return s;
}
}  // namespace

TEST_CASE("parameter counts equal the official models on NTU-60", "[unit][models]") {
  auto count = [](const std::string& b, int k) {
    ModelSpec s;
    s.backbone = parse_backbone(b);
    s.num_classes = k;
    return count_parameters(*make_classifier(s));
  };
  CHECK(count("ctrgcn", 60) == 1446672);
  CHECK(count("ctrgcn", 120) == 1462092);
  CHECK(count("stgcn", 60) == 3098832);
  CHECK(count("hdgcn", 60) == 1659980);
}

TEST_CASE("every backbone gives (N, K) logits and (N, F) features on ntu25/M2, ucla20/M1, generic", "[unit][models]") {
  auto backbone = GENERATE(as<std::string>{}, "ctrgcn", "stgcn", "hdgcn");
  struct G {
    SkeletonLayout l;
    int m;
  };
  auto g = GENERATE(values<int>({0, 1, 2}));
  G graphs[3] = {{ntu25_layout(), 2}, {ucla20_layout(), 1}, {generic7(), 2}};
  auto& gr = graphs[g];
  torch::manual_seed(0);
  auto model = make_classifier(spec(backbone, gr.l, gr.m, 8, 7));
  auto x = torch::randn({2, 3, 12, gr.l.num_joints, gr.m});
  model->eval();
  torch::NoGradGuard ng;
  auto y = model->forward(x);
  REQUIRE(y.sizes() == torch::IntArrayRef({2, 7}));
  REQUIRE(torch::isfinite(y).all().item<bool>());
  auto f = model->forward_features(x);
  REQUIRE(f.sizes() == torch::IntArrayRef({2, model->feature_dim()}));
  REQUIRE(model->feature_dim() == 32);
  REQUIRE(torch::allclose(model->classify(f), y, 1e-5, 1e-6));
}

TEST_CASE("gradient reaches every parameter (train and eval mode)", "[unit][models]") {
  auto backbone = GENERATE(as<std::string>{}, "ctrgcn", "stgcn", "hdgcn");
  auto train = GENERATE(true, false);
  torch::manual_seed(1);
  auto model = make_classifier(spec(backbone, ntu25_layout(), 2, 8));
  model->train(train);
  // alpha starts at 0 and the GCN BN at 1e-6: perturb so every branch carries signal.
  {
    torch::NoGradGuard ng;
    for (auto& p : model->named_parameters())
      if (p.key().find("alpha") != std::string::npos) p.value().fill_(0.5);
  }
  // Eval-mode BN at init is the identity, so activations grow layer by layer and the CTRGC tanh
  // saturates (exactly zero gradient) for unit-scale inputs; a small input keeps it linear.
  auto x = torch::randn({3, 3, 16, 25, 2}) * (train ? 1.0 : 0.01);
  auto loss = torch::nn::functional::cross_entropy(model->forward(x), torch::tensor({0, 1, 2}));
  loss.backward();
  for (auto& p : model->named_parameters()) {
    INFO(backbone << " " << p.key());
    REQUIRE(p.value().grad().defined());
    // In train mode a conv bias directly followed by BatchNorm has an exactly-zero gradient.
    if (!train || p.key().find("bias") == std::string::npos) REQUIRE(p.value().grad().abs().sum().item<double>() > 0);
  }
}
