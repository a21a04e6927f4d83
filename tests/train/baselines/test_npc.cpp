// NPC: the calibrated prediction on a constructed encoder whose answer is known, the KNN prior
// on a toy feature set, representative selection, the loss, output shapes, and the CLI end to end.
#include <catch2/catch.hpp>

#include <fstream>
#include <map>

#include <torch/torch.h>

#include "common/json_util.h"
#include "common/npy.h"
#include "common/skeleton_layout.h"
#include "models/factory.h"
#include "train/baselines/npc/npc_model.h"
#include "test_util.h"

using namespace ne;
using namespace ne::train;

namespace {
models::ModelSpec npc_spec(int K) {
  models::ModelSpec s;
  s.num_classes = K;
  s.base_channels = 8;
  return s;
}
}  // namespace

TEST_CASE("NPC calibrated prediction on a constructed encoder", "[unit][npc]") {
  const int K = 3;
  NpcModel m(models::make_classifier(npc_spec(K)), K);
  // the encoder ignores the FE logits and maps yhat = j to a Dirichlet concentrated on pi(j):
  // pi = (0 -> 1, 1 -> 2, 2 -> 2)
  {
    torch::NoGradGuard ng;
    m->encoder->weight.zero_();
    m->encoder->bias.fill_(-30.0);  // softplus(-30) ~ 0: alpha ~ 1 + 1/K off the target
    const int pi[3] = {1, 2, 2};
    for (int j = 0; j < K; ++j) m->encoder->weight[pi[j]][K + j] = 60.0;  // softplus(30) = 30
  }
  auto fe_logits = torch::randn({2, K});
  auto alphas = npc_all_alphas(*m, fe_logits);
  REQUIRE(alphas.sizes() == torch::IntArrayRef{2, K, K});
  REQUIRE(alphas[0][0][1].item<float>() == Approx(30 + 1 + 1.0 / K).epsilon(1e-4));
  REQUIRE(alphas[1][2][0].item<float>() == Approx(1 + 1.0 / K).epsilon(1e-4));
  // p(yhat|x): sample 0 mostly 0 -> y = 1; sample 1 = (.4, .35, .25): y = 2 gets .35 + .25 = .6
  auto p_yhat = torch::tensor({{0.8f, 0.1f, 0.1f}, {0.4f, 0.35f, 0.25f}});
  auto post = npc_calibrated_posterior(alphas, p_yhat);
  REQUIRE(post.sizes() == torch::IntArrayRef{2, K});
  REQUIRE(post.sum(1).sub(1).abs().max().item<float>() < 1e-5);
  REQUIRE(post.argmax(1)[0].item<std::int64_t>() == 1);
  REQUIRE(post.argmax(1)[1].item<std::int64_t>() == 2);  // the classifier alone would say 0
  // exact value: alpha - 1 = (30 + 1/3) on the target, 1/3 elsewhere, summing to 31
  const double mode_hit = (30.0 + 1.0 / 3.0) / 31.0, mode_off = (1.0 / 3.0) / 31.0;
  REQUIRE(post[1][2].item<float>() == Approx(0.6 * mode_hit + 0.4 * mode_off).epsilon(1e-3));
  // batched encoder passes == one pass per candidate
  for (int j = 0; j < K; ++j) {
    auto oh = torch::zeros({2, K});
    oh.select(1, j).fill_(1);
    REQUIRE(torch::allclose(m->alpha(fe_logits, oh), alphas.select(1, j)));
  }
}

TEST_CASE("NPC KNN prior: distance-weighted 10-NN and per-class representatives", "[unit][npc]") {
  // two clusters around (0,0) -> class 0 and (10,10) -> class 1, one class-2 point far away
  auto ref = torch::tensor({{0.f, 0.f}, {0.f, 1.f}, {1.f, 0.f}, {10.f, 10.f}, {10.f, 11.f}, {50.f, 50.f}});
  auto lab = torch::tensor({0, 0, 0, 1, 1, 2}, torch::kLong);
  auto q = torch::tensor({{0.2f, 0.2f}, {9.f, 9.f}, {0.f, 1.f}});
  auto p = knn_predict_proba(ref, lab, q, 3, /*k=*/3);
  REQUIRE(p.sizes() == torch::IntArrayRef{3, 3});
  REQUIRE(p.argmax(1)[0].item<std::int64_t>() == 0);
  REQUIRE(p.argmax(1)[1].item<std::int64_t>() == 1);
  // an exact match takes all the weight (scikit-learn's rule)
  REQUIRE(p[2][0].item<float>() == Approx(1.0));
  // 3-NN of (9,9): (10,10) d=1.414, (10,11) d=2.236, then (1,0) d=12.04 -> weights 1/d
  const double w1 = 1 / std::sqrt(2.0), w2 = 1 / std::sqrt(5.0), w0 = 1 / std::sqrt(64.0 + 81.0);
  REQUIRE(p[1][1].item<float>() == Approx((w1 + w2) / (w0 + w1 + w2)).epsilon(1e-4));
  // k larger than the reference set: all of it
  REQUIRE(knn_predict_proba(ref, lab, q, 3, 10).sizes() == torch::IntArrayRef{3, 3});

  // representatives: per predicted class, the sample most confident in it
  auto probs = torch::tensor({{0.6f, 0.3f, 0.1f}, {0.9f, 0.05f, 0.05f}, {0.2f, 0.7f, 0.1f}, {0.1f, 0.5f, 0.4f}});
  auto [rows, cls] = knn_representatives(probs, probs.argmax(1));
  REQUIRE(rows.size(0) == 2);  // class 2 is nobody's prediction
  REQUIRE(cls[0].item<std::int64_t>() == 0);
  REQUIRE(rows[0].item<std::int64_t>() == 1);
  REQUIRE(cls[1].item<std::int64_t>() == 1);
  REQUIRE(rows[1].item<std::int64_t>() == 2);
}

TEST_CASE("NPC prior, latent sample and loss", "[unit][npc]") {
  auto a0 = npc_alpha_prior(torch::tensor({2}, torch::kLong), 4, 5.0);
  REQUIRE(a0[0][2].item<float>() == Approx(6.25));
  REQUIRE(a0[0][0].item<float>() == Approx(1.25));
  // KL vanishes when the posterior equals the prior, and is positive otherwise
  auto l0 = npc_loss(torch::zeros({1, 4}), torch::tensor({{0.f, 0.f, 1.f, 0.f}}), a0, a0.clone(), 1.0);
  REQUIRE(l0.kl.item<float>() == Approx(0.0).margin(1e-6));
  REQUIRE(l0.recon.item<float>() == Approx(4 * std::log(2.0)));
  auto a = torch::full({1, 4}, 2.0f);
  auto l1 = npc_loss(torch::zeros({1, 4}), torch::tensor({{0.f, 0.f, 1.f, 0.f}}), a0, a, 0.5);
  REQUIRE(l1.kl.item<float>() > 0);
  REQUIRE(l1.total.item<float>() == Approx(l1.recon.item<float>() + 0.5 * l1.kl.item<float>()));
  auto z = npc_latent_sample(torch::full({64, 4}, 3.0f));
  REQUIRE(torch::isfinite(z).all().item<bool>());
  REQUIRE((z > 0).all().item<bool>());
}

TEST_CASE("npc CLI on a tiny classifier writes scores, confusion and result", "[e2e][npc]") {
  test::TempDir dir("ne-npc");
  const auto ds = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 4 --frames 48 --min-length 32 --max-length 48");
  auto t = test::run_cli("train --dataset " + ds + " --noise 0.5 --base-channels 8 --window 16 --batch-size 8 "
                         "--epochs 2 --set schedule.warmup_epochs=1 --out " + (dir / "runs").string() +
                         " --name ce");
  INFO(t.output);
  REQUIRE(t.code == 0);
  auto n = test::run_cli("npc --ckpt " + (dir / "runs/ce/expert.pt").string() + " --dataset " + ds +
                         " --epochs 1 --min-steps 20 --batch-size 8 --out " + (dir / "npc").string());
  INFO(n.output);
  REQUIRE(n.code == 0);
  auto res = json::read_file(dir / "npc/result.json");
  REQUIRE(res["method"] == "npc");
  REQUIRE(res["top1"].get<double>() >= 0);
  // 64 training samples / batch 8 = 8 steps per epoch: --min-steps 20 turns 1 epoch into 3
  REQUIRE(res["epochs"] == 3);
  {
    std::ifstream m(dir / "npc/metrics.jsonl");
    std::string line;
    int lines = 0;
    while (std::getline(m, line)) ++lines;
    REQUIRE(lines == 3);
  }
  std::vector<std::int64_t> shape;
  auto sc = npy::load<float>(dir / "npc/test_scores.npy", &shape);
  REQUIRE(shape.size() == 2);
  REQUIRE(shape[1] == 4);
  for (float v : sc) REQUIRE(std::isfinite(v));
  REQUIRE(std::filesystem::exists(dir / "npc/confusion.csv"));
  REQUIRE(std::filesystem::exists(dir / "npc/npc_model.pt"));
  // NPC runs on the Trainer: killed mid-run (step 10 of 24, inside epoch 2) and resumed, it ends
  // with the same calibrated scores to the bit as the uninterrupted run
  const std::string npc_args = "npc --ckpt " + (dir / "runs/ce/expert.pt").string() + " --dataset " + ds +
                               " --epochs 1 --min-steps 20 --batch-size 8 --out " + (dir / "npc-killed").string();
  auto killed = test::run_cli(npc_args + " --abort-after-steps 10");
  REQUIRE(killed.code != 0);
  REQUIRE_FALSE(std::filesystem::exists(dir / "npc-killed/result.json"));
  auto resumed = test::run_cli(npc_args + " --resume");
  INFO(resumed.output);
  REQUIRE(resumed.code == 0);
  REQUIRE(resumed.output.find("resuming") != std::string::npos);
  std::vector<std::int64_t> shape2;
  auto sc2 = npy::load<float>(dir / "npc-killed/test_scores.npy", &shape2);
  REQUIRE(shape2 == shape);
  REQUIRE(sc2 == sc);
  // the classifier was not changed: a missing --ckpt is a clear error
  auto bad = test::run_cli("npc --ckpt " + (dir / "nope.pt").string() + " --out " + (dir / "x").string());
  REQUIRE(bad.code != 0);
  REQUIRE(bad.output.find("--ckpt") != std::string::npos);
}

TEST_CASE("NPC's feature extractor: every backbone on NTU-25 and NW-UCLA-20 gets a fresh last layer only",
          "[unit][npc]") {
  const auto backbone = GENERATE(as<std::string>{}, "ctrgcn", "stgcn", "hdgcn");
  const bool ucla = GENERATE(false, true);
  models::ModelSpec spec;
  spec.backbone = models::parse_backbone(backbone);
  spec.base_channels = 8;
  spec.num_classes = 5;
  spec.persons = ucla ? 1 : 2;
  spec.layout = ucla ? ucla20_layout() : ntu25_layout();
  INFO(backbone << (ucla ? " ucla20" : " ntu25"));
  torch::manual_seed(1);
  auto net = models::make_classifier(spec);
  std::map<std::string, torch::Tensor> before;
  for (auto& p : net->named_parameters()) before[p.key()] = p.value().detach().clone();
  torch::manual_seed(2);
  reset_last_layer(*net);
  int changed = 0;
  for (auto& p : net->named_parameters()) {
    const bool last = p.key().rfind("fc.", 0) == 0 || p.key().rfind("fcn.", 0) == 0;
    if (!torch::equal(p.value(), before[p.key()])) {
      ++changed;
      REQUIRE(last);
    }
  }
  REQUIRE(changed >= 1);
  // the NPC model runs on it: alphas for all K candidate labels in one op, posterior sums to 1
  NpcModel m(net, 5);
  m->eval();
  torch::NoGradGuard ng;
  auto x = torch::randn({2, 3, 16, spec.layout.num_joints, spec.persons});
  auto post = npc_calibrated_posterior(npc_all_alphas(*m, m->fe->forward(x)), torch::softmax(net->forward(x), 1));
  REQUIRE(post.sizes() == torch::IntArrayRef({2, 5}));
  REQUIRE(torch::allclose(post.sum(1), torch::ones({2}), 1e-4, 1e-5));
}
