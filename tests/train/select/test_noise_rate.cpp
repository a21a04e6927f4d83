// Noise-rate estimation (select/noise_rate.h) and the confident-learning suspect ranking
// (select/suspects.h) on inputs whose answer is known.
#include <catch2/catch.hpp>

#include <random>

#include "common/error.h"
#include "train/config.h"
#include "train/select/noise_rate.h"
#include "train/select/suspects.h"

using namespace ne;
using namespace ne::train;

namespace {
// n0 low-loss (clean) and n1 high-loss (mislabelled) samples
std::vector<double> two_groups(int n0, double m0, double s0, int n1, double m1, double s1, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> a(m0, s0), b(m1, s1);
  std::vector<double> x;
  for (int i = 0; i < n0; ++i) x.push_back(std::max(0.0, a(rng)));
  for (int i = 0; i < n1; ++i) x.push_back(std::max(0.0, b(rng)));
  std::shuffle(x.begin(), x.end(), rng);
  return x;
}
}  // namespace

TEST_CASE("two-Gaussian EM recovers the weights, means and variances of a known mixture", "[unit][noise-rate]") {
  auto x = two_groups(600, 0.2, 0.05, 400, 0.7, 0.1, 3);
  auto m = fit_two_gaussians(x);
  CHECK(m.weight[1] == Approx(0.4).margin(0.02));
  CHECK(m.mean[0] == Approx(0.2).margin(0.01));
  CHECK(m.mean[1] == Approx(0.7).margin(0.02));
  CHECK(std::sqrt(m.var[0]) == Approx(0.05).margin(0.01));
  CHECK(std::sqrt(m.var[1]) == Approx(0.1).margin(0.015));
  CHECK(m.noisy_posterior(0.15) < 0.01);
  CHECK(m.noisy_posterior(0.9) > 0.99);
  // the components are ordered by mean whatever the data order
  std::reverse(x.begin(), x.end());
  CHECK(fit_two_gaussians(x).mean[0] < fit_two_gaussians(x).mean[1]);
}

TEST_CASE("noise-rate estimate: value and bootstrap interval bracket the truth, reproducible by seed",
          "[unit][noise-rate]") {
  for (double rate : {0.2, 0.5, 0.8}) {
    INFO(rate);
    const int n1 = static_cast<int>(1000 * rate);
    // losses on a raw CE scale: the estimator normalises them itself
    auto x = two_groups(1000 - n1, 0.6, 0.3, n1, 2.6, 0.5, 11);
    auto e = estimate_noise_rate(x, 5, 100);
    CHECK(e.value == Approx(rate).margin(0.03));
    CHECK(e.low <= e.value);
    CHECK(e.high >= e.value);
    CHECK(e.low < rate + 0.03);
    CHECK(e.high > rate - 0.03);
    CHECK(e.high - e.low < 0.1);
    CHECK(e.samples == 1000);
    auto again = estimate_noise_rate(x, 5, 100);
    CHECK(again.low == e.low);
    CHECK(again.high == e.high);
    CHECK(e.to_json().at("value") == e.value);
  }
  CHECK_THROWS_AS(estimate_noise_rate({1.0}, 1), ConfigError);
  CHECK_THROWS_AS(estimate_noise_rate({1.0, std::nan("")}, 1), Error);
}

TEST_CASE("forget rate config: a number, true (-1) or auto, and auto needs a warm-up", "[unit][noise-rate][config]") {
  TrainConfig c;
  c.dataset = "x";
  c.merge_json({{"method", {{"forget_rate", "auto"}, {"name", "coteach"}, {"warmup_epochs", 2}}}}, "t");
  CHECK(c.method.forget_rate.is_auto());
  CHECK(c.to_json()["method"]["forget_rate"] == "auto");
  c.validate();
  c.merge_json({{"method", {{"warmup_epochs", 0}}}}, "t");
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("warmup_epochs >= 1"));
  c.merge_json({{"method", {{"forget_rate", 0.3}}}}, "t");
  CHECK(c.method.forget_rate.is_given());
  CHECK(c.method.forget_rate.value == 0.3);
  c.merge_json({{"method", {{"forget_rate", -1}}}}, "t");
  CHECK(c.method.forget_rate.kind == ForgetRate::Kind::true_ratio);
  CHECK(c.to_json()["method"]["forget_rate"] == -1.0);  // the written form of older run configs
  CHECK(ForgetRate::parse("true").kind == ForgetRate::Kind::true_ratio);
  CHECK(ForgetRate::parse("0.25").value == 0.25);
  CHECK_THROWS_WITH(ForgetRate::parse("half"), Catch::Contains("\"auto\""));
  CHECK_THROWS_WITH(c.merge_json({{"method", {{"forget_rate", "sometimes"}}}}, "t"), Catch::Contains("forget_rate"));
  c.merge_json({{"method", {{"forget_rate", 1.5}}}}, "t");
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("[0, 1)"));
}

TEST_CASE("confident learning: per-class thresholds, flagged samples, proposed labels, ranking", "[unit][suspects]") {
  // 3 classes, 6 samples; rows are probabilities
  const std::vector<float> p = {
      0.8f, 0.1f, 0.1f,  // 0: given 0, clean
      0.7f, 0.2f, 0.1f,  // 1: given 0, clean
      0.1f, 0.8f, 0.1f,  // 2: given 1, clean
      0.9f, 0.05f, 0.05f,  // 3: given 1 -> confidently class 0
      0.1f, 0.1f, 0.8f,  // 4: given 2, clean
      0.2f, 0.5f, 0.3f,  // 5: given 2 -> class 1 (0.5 >= t_1)
  };
  const std::vector<std::int64_t> given = {0, 0, 1, 1, 2, 2};
  auto r = rank_suspects(p, given, 3);
  CHECK(r.thresholds[0] == Approx(0.75));
  CHECK(r.thresholds[1] == Approx((0.8 + 0.05) / 2));
  CHECK(r.thresholds[2] == Approx((0.8 + 0.3) / 2));
  CHECK(r.flagged == std::vector<bool>{false, false, false, true, false, true});
  CHECK(r.proposed == std::vector<std::int64_t>{0, 0, 1, 0, 2, 1});
  // flagged first, by p_given: sample 3 (0.05) then 5 (0.3); then the rest by p_given
  CHECK(r.order == std::vector<std::int64_t>{3, 5, 1, 0, 2, 4});
  CHECK_THROWS_AS(rank_suspects(p, {0, 0, 1, 1, 2, 7}, 3), DataError);
  CHECK_THROWS_AS(rank_suspects(p, {0, 0, 1}, 3), Error);
}
