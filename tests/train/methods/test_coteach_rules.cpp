// Co-teaching's rules: the forget-rate ramp, the small-loss exchange, the debiased rank.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <set>

#include "test_util.h"

#include "common/error.h"
#include "train/config.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "train/pipeline/ensemble.h"
#include "train/pipeline/stage_runner.h"
#include "train/engine/evaluator.h"
#include "train/engine/coteach_plan.h"
#include "train/methods/coteach.h"
#include "train/select/selector.h"
#include "train/engine/val_split.h"

using namespace ne;
using namespace ne::train;

TEST_CASE("forget-rate ramp R(T): linspace(0, tau^c, T_k) then tau", "[unit][coteach]") {
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 0) == Approx(0.0));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 1) == Approx(0.5 / 9));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 9) == Approx(0.5));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 30) == Approx(0.5));
  // the reference applies the exponent to the ramp's end value only
  REQUIRE(forget_rate_at(0.5, 10, 2.0, 9) == Approx(0.25));
  // a warm-up of W epochs on every sample shifts the ramp by W
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 4, 5) == 0.0);
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 5, 5) == 0.0);
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 6, 5) == Approx(0.5 / 9));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 14, 5) == Approx(0.5));
  REQUIRE(forget_rate_at(0.5, 10, 2.0, 10) == Approx(0.5));
}

TEST_CASE("small-loss selection keeps int((1-forget)*B) samples, each net learns from its peer's", "[unit][coteach]") {
  auto ce1 = torch::tensor({0.9f, 0.1f, 0.5f, 0.3f, 2.0f, 0.05f, 1.0f, 0.7f});
  auto ce2 = torch::tensor({0.2f, 1.5f, 0.4f, 0.1f, 0.3f, 2.5f, 0.6f, 0.9f});
  auto keep = small_loss_indices(ce1, 0.5);
  REQUIRE(keep.size(0) == 4);
  std::set<std::int64_t> k1;
  for (int i = 0; i < 4; ++i) k1.insert(keep[i].item<std::int64_t>());
  REQUIRE(k1 == std::set<std::int64_t>{5, 1, 3, 2});
  REQUIRE(small_loss_indices(ce1, 0.3).size(0) == 5);  // int(0.7 * 8) = 5
  REQUIRE(small_loss_indices(ce1, 0.0).size(0) == 8);
  auto r = coteach_losses(ce1, ce2, 0.5);
  // net 2 keeps {3, 0, 4, 2}: net 1's loss is the mean of ce1 over those
  REQUIRE(r.loss1.item<float>() == Approx((0.3f + 0.9f + 2.0f + 0.5f) / 4));
  // net 1 keeps {5, 1, 3, 2}: net 2's loss is the mean of ce2 over those
  REQUIRE(r.loss2.item<float>() == Approx((2.5f + 1.5f + 0.1f + 0.4f) / 4));
  // gradients flow only into the peer-selected samples
  auto a = ce1.clone().requires_grad_(true), b = ce2.clone().requires_grad_(true);
  auto rr = coteach_losses(a, b, 0.5);
  (rr.loss1 + rr.loss2).backward();
  REQUIRE(a.grad()[3].item<float>() == Approx(0.25f));
  REQUIRE(a.grad()[5].item<float>() == 0.f);  // kept by net 1 itself, not by its peer
  REQUIRE(b.grad()[5].item<float>() == Approx(0.25f));
}

TEST_CASE("debiased small-loss rank: a net that favours a class keeps each label's relatively likely samples",
          "[unit][coteach]") {
  // a near-chance net that predicts class 0 for everything; labels 0, 0, 1, 1
  auto p = torch::tensor({{0.95f, 0.05f}, {0.85f, 0.15f}, {0.90f, 0.10f}, {0.80f, 0.20f}});
  auto logits = p.log();
  auto y = torch::tensor({0, 0, 1, 1}, torch::kLong);
  auto ce = per_sample_ce(logits, y);
  // the plain rule keeps the two samples labelled with the favoured class
  auto plain = small_loss_indices(ce, 0.5);
  REQUIRE(std::set<std::int64_t>{plain[0].item<std::int64_t>(), plain[1].item<std::int64_t>()} ==
          std::set<std::int64_t>{0, 1});
  // rank = ce + log p_bar(y), p_bar = (0.875, 0.125)
  auto rank = debiased_rank(logits, y, ce);
  REQUIRE(rank[0].item<float>() == Approx(-std::log(0.95 / 0.875)).margin(1e-5));
  REQUIRE(rank[3].item<float>() == Approx(-std::log(0.20 / 0.125)).margin(1e-5));
  auto r = coteach_losses(ce, ce, 0.5, 1, rank, rank);
  // one sample of each label: 3 (0.20 against 0.125) and 0 (0.95 against 0.875)
  REQUIRE(r.keep1[0].item<std::int64_t>() == 3);
  REQUIRE(r.keep1[1].item<std::int64_t>() == 0);
  // the losses stay the plain CE of the kept samples
  REQUIRE(r.loss1.item<float>() == Approx((ce[3].item<float>() + ce[0].item<float>()) / 2));
  // per group (rows 0, 2 and 1, 3): p_bar of group 0 is (0.925, 0.075)
  auto rank2 = debiased_rank(logits, y, ce, 2);
  REQUIRE(rank2[2].item<float>() == Approx(-std::log(0.10 / 0.075)).margin(1e-5));
  REQUIRE(rank2[1].item<float>() == Approx(-std::log(0.85 / 0.825)).margin(1e-5));
  // a net whose mean prediction is uniform ranks as the plain rule does
  auto q = torch::tensor({{0.9f, 0.1f}, {0.1f, 0.9f}, {0.3f, 0.7f}, {0.7f, 0.3f}});
  auto ceq = per_sample_ce(q.log(), y);
  REQUIRE(torch::allclose(debiased_rank(q.log(), y, ceq), ceq + std::log(0.5)));
}
