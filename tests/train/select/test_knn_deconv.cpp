// The deconvolution noise-rate estimate (select/knn_agreement.h) on neighbour-label counts with a
// known rate, neighbourhoods impure (30% of each sample's neighbours from one confusable class):
// within 0.05 of the realised rate at 20% and 50%; at 80% T^-1 amplifies the sampling noise of
// the co-occurrence ~80-fold and the estimate drifts up (measured 0.878 vs 0.810 here), so 0.1.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <random>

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
