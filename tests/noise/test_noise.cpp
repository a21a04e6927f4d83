#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

#include "common/error.h"
#include "noise/noise.h"

using namespace ne;
using namespace ne::noise;

namespace {
std::vector<std::int64_t> balanced_labels(int K, int per_class) {
  std::vector<std::int64_t> y;
  for (int i = 0; i < per_class; ++i)
    for (int c = 0; c < K; ++c) y.push_back(c);
  return y;
}
}  // namespace

TEST_CASE("symmetric exact: floor(rN) flips, never to the same class, targets uniform", "[unit][noise]") {
  const int K = 10;
  auto y = balanced_labels(K, 1000);  // N = 10,000
  for (double r : {0.2, 0.5, 0.8, 0.333}) {
    auto res = inject_symmetric(y, K, r, 7, "exact");
    REQUIRE(res.flipped == static_cast<std::int64_t>(std::floor(r * y.size() + 1e-9)));
    REQUIRE(res.realised_rate == Approx(std::floor(r * y.size() + 1e-9) / y.size()));
    // no self-flips: exactly floor(rN) labels differ from the truth (a flip to the same class would
    // leave fewer), and the transition diagonal counts exactly the unchanged ones
    std::int64_t differ = 0, diag = 0;
    for (size_t i = 0; i < y.size(); ++i) differ += res.labels[i] != y[i];
    for (int c = 0; c < K; ++c) diag += res.transitions[c][c];
    REQUIRE(differ == res.flipped);
    REQUIRE(diag == static_cast<std::int64_t>(y.size()) - differ);
  }
  // chi-square test of uniformity of the flip targets over the K-1 other classes, pooled
  auto res = inject_symmetric(y, K, 0.8, 11, "exact");
  // For each true class, the flips are spread uniformly over the 9 others: pool the relative offset.
  std::vector<double> counts(K - 1, 0.0);
  for (int c = 0; c < K; ++c)
    for (int d = 0; d < K; ++d)
      if (d != c) counts[(d - c + K) % K - 1] += res.transitions[c][d];
  double total = std::accumulate(counts.begin(), counts.end(), 0.0);
  double chi2 = 0;
  for (double n : counts) chi2 += (n - total / (K - 1)) * (n - total / (K - 1)) / (total / (K - 1));
  REQUIRE(total == 8000);
  REQUIRE(chi2 < 26.1);  // chi-square(8 dof) 0.999 quantile
  // per-cell uniformity across the full matrix (72 off-diagonal cells)
  double chi2_cells = 0;
  for (int c = 0; c < K; ++c) {
    double row = 0;
    for (int d = 0; d < K; ++d) row += d == c ? 0 : res.transitions[c][d];
    for (int d = 0; d < K; ++d)
      if (d != c) chi2_cells += std::pow(res.transitions[c][d] - row / (K - 1), 2) / (row / (K - 1));
  }
  REQUIRE(chi2_cells < 116.0);  // chi-square(80 dof) ~0.995 quantile
}

TEST_CASE("symmetric uniform-all: expected flip rate r, true class may be redrawn", "[unit][noise]") {
  auto y = balanced_labels(5, 4000);
  auto res = inject_symmetric(y, 5, 0.4, 3, "uniform-all");
  REQUIRE(res.realised_rate == Approx(0.4).margin(0.015));
}

TEST_CASE("noise is deterministic by seed and differs across seeds", "[unit][noise]") {
  auto y = balanced_labels(12, 50);
  NoiseOptions o;
  o.ratio = 0.5;
  o.seed = 42;
  auto a = inject(y, 12, o), b = inject(y, 12, o);
  REQUIRE(a.labels == b.labels);
  o.seed = 43;
  REQUIRE(inject(y, 12, o).labels != a.labels);
  o.type = NoiseType::asymmetric;
  REQUIRE(inject(y, 12, o).labels == inject(y, 12, o).labels);
}

TEST_CASE("asymmetric: exact count, partner share close to q, the rest avoids c and partner", "[unit][noise]") {
  const int K = 8;
  auto y = balanced_labels(K, 1500);
  auto partners = cyclic_partners(K);
  for (double q : {0.6, 0.9}) {
    auto res = inject_asymmetric(y, K, 0.4, q, partners, 5);
    REQUIRE(res.flipped == static_cast<std::int64_t>(0.4 * y.size()));
    std::int64_t to_partner = 0;
    for (int c = 0; c < K; ++c) to_partner += res.transitions[c][partners[c]];
    double share = double(to_partner) / res.flipped;
    // binomial sd = sqrt(q(1-q)/4800) < 0.0071
    REQUIRE(share == Approx(q).margin(0.03));
    // the rest goes uniformly to the K-2 classes other than c and its partner: pool the offsets
    // d - c (mod K) of those flips over the classes (partner = c + 1 here, so offsets 2..K-1)
    std::vector<double> rest(K, 0.0);
    for (int c = 0; c < K; ++c)
      for (int d = 0; d < K; ++d)
        if (d != c && d != partners[c]) rest[(d - c + K) % K] += res.transitions[c][d];
    REQUIRE(rest[0] == 0);
    REQUIRE(rest[1] == 0);
    const double n_rest = std::accumulate(rest.begin(), rest.end(), 0.0), e = n_rest / (K - 2);
    REQUIRE(n_rest == res.flipped - to_partner);
    double chi2 = 0;
    for (int o = 2; o < K; ++o) chi2 += (rest[o] - e) * (rest[o] - e) / e;
    REQUIRE(chi2 < 20.5);  // chi-square(5 dof) 0.999 quantile
  }
  // a custom partner map is honoured
  std::vector<int> p = {3, 2, 1, 0, 5, 4, 7, 6};
  auto res = inject_asymmetric(y, K, 0.5, 1.0, p, 9);
  for (int c = 0; c < K; ++c)
    for (int d = 0; d < K; ++d)
      if (d != c && d != p[c]) REQUIRE(res.transitions[c][d] == 0);
}

TEST_CASE("partners from a confusion matrix: most-confused other class", "[unit][noise]") {
  std::vector<std::vector<std::int64_t>> cm = {{10, 2, 5}, {1, 9, 0}, {0, 0, 7}};
  auto p = partners_from_confusion(cm);
  REQUIRE(p == std::vector<int>{2, 0, 0});  // class 2 never confused: cyclic next (0)
}

TEST_CASE("instance-dependent: mean rate near r, depends on features", "[unit][noise]") {
  const int K = 6, D = 20, N = 6000;
  std::vector<std::int64_t> y(N);
  std::vector<float> f(static_cast<std::size_t>(N) * D);
  {
    std::uint64_t s = 12345;
    for (auto& v : f) {
      s = s * 6364136223846793005ULL + 1442695040888963407ULL;
      v = static_cast<float>((s >> 33) % 1000) / 1000.f;
    }
    for (int i = 0; i < N; ++i) y[i] = i % K;
  }
  auto res = inject_instance(y, K, 0.4, 0.1, f, D, 3);
  REQUIRE(res.realised_rate == Approx(0.4).margin(0.03));
  for (int c = 0; c < K; ++c) REQUIRE(res.transitions[c][c] > 0);
  // identical features and seed -> identical labels; other features -> other labels
  REQUIRE(inject_instance(y, K, 0.4, 0.1, f, D, 3).labels == res.labels);
  auto f2 = f;
  std::reverse(f2.begin(), f2.end());
  REQUIRE(inject_instance(y, K, 0.4, 0.1, f2, D, 3).labels != res.labels);
  // flip targets are not uniform: the feature projection concentrates them
  double max_share = 0;
  for (int c = 0; c < K; ++c) {
    std::int64_t flips = 0, top = 0;
    for (int d = 0; d < K; ++d)
      if (d != c) {
        flips += res.transitions[c][d];
        top = std::max(top, res.transitions[c][d]);
      }
    max_share = std::max(max_share, double(top) / flips);
  }
  REQUIRE(max_share > 1.0 / (K - 1) + 0.05);
}

TEST_CASE("noise options are validated", "[unit][noise]") {
  NoiseOptions o;
  o.ratio = 1.5;
  REQUIRE_THROWS_AS(o.validate(10), ConfigError);
  o.ratio = 0.5;
  o.variant = "bogus";
  REQUIRE_THROWS_WITH(o.validate(10), Catch::Contains("exact, uniform-all"));
  o.variant = "exact";
  o.partners = {1, 0};
  REQUIRE_THROWS_WITH(o.validate(3), Catch::Contains("partner map has 2 entries"));
  REQUIRE_THROWS_WITH(parse_noise_type("pairflip"), Catch::Contains("symmetric, asymmetric, instance"));
}
