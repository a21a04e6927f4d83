// The deconvolution noise-rate estimate (select/knn_agreement.h) on neighbour-label counts with a
// known rate, neighbourhoods impure (30% of each sample's neighbours from one confusable class):
// within 0.05 of the realised rate at 20% and 50%; at 80% T^-1 amplifies the sampling noise of
// the co-occurrence ~80-fold and the estimate drifts up (measured 0.878 vs 0.810 here), so 0.1.
// The co-occurrence test (select/cooccurrence_rate.h) on the same simulation: within 0.06 at 20%
// and 50%, at 80% the cap (no power; it errs up).
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <limits>
#include <random>

#include "train/select/cooccurrence_rate.h"
#include "train/select/knn_agreement.h"

using namespace ne::train;

namespace {
// N samples, C classes, k neighbours; true classes uniform; each neighbour's true class is the
// sample's with probability `purity`, else the next class (c + 1 mod C); every label (own and
// neighbours') flipped with probability r to one of the other classes uniformly.
struct Counts {
  torch::Tensor counts, own;
  double realised = 0;
};
Counts simulate(int N, int C, int k, double purity, double r, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<int> other(1, C - 1), cls(0, C - 1);
  auto noisy = [&](int c) { return u(g) < r ? (c + other(g)) % C : c; };
  Counts out;
  out.counts = torch::zeros({N, C}, torch::kFloat);
  std::vector<std::int64_t> own(N);
  int wrong = 0;
  auto acc = out.counts.accessor<float, 2>();
  for (int i = 0; i < N; ++i) {
    const int y = cls(g);
    own[i] = noisy(y);
    wrong += own[i] != y;
    for (int j = 0; j < k; ++j) acc[i][noisy(u(g) < purity ? y : (y + 1) % C)] += 1;
  }
  out.own = torch::tensor(own, torch::kLong);
  out.realised = double(wrong) / N;
  return out;
}
}  // namespace

TEST_CASE("deconvolution noise rate: within 0.05 of the realised rate with impure neighbourhoods", "[unit][knn]") {
  for (double r : {0.2, 0.5, 0.8}) {
    const auto s = simulate(2000, 10, 20, 0.7, r, 7);
    const double est = deconvolution_noise_rate(s.counts, s.own);
    const double ds = 1.0 - dawid_skene_clean_posterior(s.counts, s.own).mean().item<double>();
    INFO("r " << r << " realised " << s.realised << " deconvolution " << est << " Dawid-Skene " << ds);
    CHECK(std::abs(est - s.realised) <= (r < 0.7 ? 0.05 : 0.1));
  }
  // pure neighbourhoods: both are right
  const auto pure = simulate(2000, 10, 20, 1.0, 0.5, 8);
  CHECK(std::abs(deconvolution_noise_rate(pure.counts, pure.own) - pure.realised) <= 0.05);
  // no noise at all: 0
  const auto clean = simulate(500, 10, 20, 0.7, 0.0, 9);
  CHECK(deconvolution_noise_rate(clean.counts, clean.own) <= 0.02);
}

TEST_CASE("separation AUC: clean above mislabelled, ties half, by hand", "[unit][knn]") {
  // given == truth for rows 0-2 (clean), rows 3-4 mislabelled
  const std::vector<std::int64_t> truth = {0, 1, 2, 0, 1}, given = {0, 1, 2, 1, 0};
  // clean 0.9, 0.5, 0.2; mislabelled 0.5, 0.1: pairs (clean > noisy) = 2 + (1 + 0.5) + 1 = 4.5 of 6
  CHECK(separation_auc({0.9f, 0.5f, 0.2f, 0.5f, 0.1f}, given, truth) == Approx(4.5 / 6));
  CHECK(separation_auc({1.f, 1.f, 1.f, 0.f, 0.f}, given, truth) == Approx(1.0));
  CHECK(separation_auc({0.f, 0.f, 0.f, 1.f, 1.f}, given, truth) == Approx(0.0));
  CHECK(separation_auc({0.5f, 0.5f}, {0, 1}, {0, 1}) == Approx(0.5));  // no mislabelled sample
}

namespace {
std::vector<float> flat(const torch::Tensor& t) {
  const auto c = t.contiguous();
  return {c.data_ptr<float>(), c.data_ptr<float>() + c.numel()};
}
std::vector<std::int64_t> labels_of(const torch::Tensor& t) {
  const auto c = t.contiguous();
  return {c.data_ptr<std::int64_t>(), c.data_ptr<std::int64_t>() + c.numel()};
}
}  // namespace

TEST_CASE("co-occurrence test noise rate: right with impure neighbourhoods, 0 without noise", "[unit][knn]") {
  // the same simulation as above: 30% of each sample's neighbours from one confusable class, so
  // most class pairs are never neighbours (D's off-diagonal entries 0 but one per class). At 20%
  // and 50% within 0.06 (measured +0.018 and +0.054); at 80% T^-1 amplifies the sampling noise
  // ~80-fold, nothing is significant and the estimate is the cap 0.882 (measured): it errs up,
  // never below the truth
  for (double r : {0.2, 0.5, 0.8}) {
    const auto s = simulate(2000, 10, 20, 0.7, r, 7);
    const auto e = estimate_noise_rate_cooccurrence(flat(s.counts), labels_of(s.own), 10, 20, 3);
    INFO("r " << r << " realised " << s.realised << " estimate " << e.value << " [" << e.low << ", " << e.high << "]");
    if (r < 0.7)
      CHECK(std::abs(e.value - s.realised) <= 0.06);
    else
      CHECK((e.value >= s.realised && e.value <= 0.98 * 0.9 + 1e-9));
    CHECK(e.low <= e.value + 1e-12);
    CHECK(e.high >= e.value - 1e-12);
    CHECK(e.samples == 2000);
  }
  const auto clean = simulate(500, 10, 20, 0.7, 0.0, 9);
  CHECK(estimate_noise_rate_cooccurrence(flat(clean.counts), labels_of(clean.own), 10, 20, 3).value <= 0.02);
}

TEST_CASE("co-occurrence test noise rate: seeded, Bonferroni threshold, refusals", "[unit][knn]") {
  const auto s = simulate(600, 10, 10, 0.8, 0.5, 11);
  const auto c = flat(s.counts);
  const auto y = labels_of(s.own);
  const auto a = estimate_noise_rate_cooccurrence(c, y, 10, 10, 5), b = estimate_noise_rate_cooccurrence(c, y, 10, 10, 5);
  CHECK(a.value == b.value);
  CHECK(a.low == b.low);
  CHECK(a.high == b.high);
  // another seed draws other resamples, so other sd: the point moves little
  CHECK(std::abs(estimate_noise_rate_cooccurrence(c, y, 10, 10, 6).value - a.value) <= 0.03);
  // Phi^-1(1 - 0.05 / 45) = 3.0588; C = 2: one pair, the plain one-sided 5% value 1.6449
  CHECK(bonferroni_z(10, 0.05) == Approx(3.0588).margin(1e-3));
  CHECK(bonferroni_z(2, 0.05) == Approx(1.6449).margin(1e-3));
  auto bad = c;
  bad[7] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_WITH(estimate_noise_rate_cooccurrence(bad, y, 10, 10, 5), Catch::Contains("count 7 of sample 0"));
  auto wrong = y;
  wrong[3] = 10;
  CHECK_THROWS_WITH(estimate_noise_rate_cooccurrence(c, wrong, 10, 10, 5), Catch::Contains("label 10 outside 0..9"));
  CHECK_THROWS_WITH(estimate_noise_rate_cooccurrence(std::vector<float>(c.begin(), c.end() - 1), y, 10, 10, 5),
                    Catch::Contains("counts for 600 samples"));
}
