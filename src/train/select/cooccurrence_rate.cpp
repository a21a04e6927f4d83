#include "train/select/cooccurrence_rate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <fmt/format.h>

#include "common/error.h"

namespace ne::train {

namespace {

// The symmetrised, normalised co-occurrence of (own label, neighbour label) with sample weights w
// (C x C row-major, appended to out).
void cooccurrence(const std::vector<float>& counts, const std::vector<std::int64_t>& own, int C,
                  const std::vector<double>& w, std::vector<double>& out) {
  std::vector<double> M(static_cast<std::size_t>(C) * C, 0.0);
  double total = 0;
  for (std::size_t i = 0; i < own.size(); ++i) {
    if (w[i] == 0) continue;
    const float* row = counts.data() + i * C;
    double* m = M.data() + own[i] * C;
    for (int b = 0; b < C; ++b) m[b] += w[i] * row[b], total += w[i] * row[b];
  }
  total = std::max(total, 1e-300);
  for (int a = 0; a < C; ++a)
    for (int b = a; b < C; ++b) {
      const double v = 0.5 * (M[a * C + b] + M[b * C + a]) / total;
      M[a * C + b] = M[b * C + a] = v;
    }
  out.insert(out.end(), M.begin(), M.end());
}

// Replicate 0: the data's co-occurrence; 1..B: bootstrap resamples of the samples
// (multiplicities as weights). Per replicate its upper-triangle entries and row sums.
struct Replicates {
  std::vector<std::pair<int, int>> pairs;
  std::vector<double> entry, rowsum;  // (B + 1) x pairs, (B + 1) x C
};

Replicates replicates(const std::vector<float>& counts, const std::vector<std::int64_t>& own, int C, int B,
                      std::uint64_t seed) {
  const auto N = own.size();
  std::vector<double> Ms;
  Ms.reserve(static_cast<std::size_t>(B + 1) * C * C);
  std::vector<double> w(N, 1.0);
  cooccurrence(counts, own, C, w, Ms);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, N - 1);
  for (int b = 0; b < B; ++b) {
    std::fill(w.begin(), w.end(), 0.0);
    for (std::size_t i = 0; i < N; ++i) w[pick(rng)] += 1;
    cooccurrence(counts, own, C, w, Ms);
  }
  Replicates out;
  for (int a = 0; a < C; ++a)
    for (int b = a + 1; b < C; ++b) out.pairs.emplace_back(a, b);
  const std::size_t P = out.pairs.size(), R = B + 1;
  out.entry.resize(R * P);
  out.rowsum.assign(R * C, 0.0);
  for (std::size_t r = 0; r < R; ++r) {
    const double* M = Ms.data() + r * C * C;
    for (std::size_t p = 0; p < P; ++p) out.entry[r * P + p] = M[out.pairs[p].first * C + out.pairs[p].second];
    for (int a = 0; a < C; ++a)
      for (int b = 0; b < C; ++b) out.rowsum[r * C + a] += M[a * C + b];
  }
  return out;
}

}  // namespace

double bonferroni_z(int num_classes, double family_alpha) {
  NE_CHECK(num_classes >= 2 && family_alpha > 0 && family_alpha < 1, ConfigError,
           "co-occurrence test: {} classes and size {} (need >= 2 classes and a size in (0, 1))", num_classes,
           family_alpha);
  const double p = family_alpha / (num_classes * (num_classes - 1) / 2.0);
  // upper tail 0.5 erfc(z / sqrt 2) = p, by bisection
  double lo = 0, hi = 40;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

NoiseRateEstimate estimate_noise_rate_cooccurrence(const std::vector<float>& counts, const std::vector<std::int64_t>& own,
                                                   int C, int k, std::uint64_t seed, const CooccurrenceOptions& opt) {
  const auto N = own.size();
  NE_CHECK(N >= 2, DataError, "co-occurrence noise rate: need at least 2 samples, got {}", N);
  NE_CHECK(C >= 2 && counts.size() == N * static_cast<std::size_t>(C), DataError,
           "co-occurrence noise rate: {} counts for {} samples x {} classes", counts.size(), N, C);
  NE_CHECK(opt.bootstrap >= 2 && opt.step > 0 && opt.step < 0.5, ConfigError,
           "co-occurrence noise rate: bootstrap {} (>= 2) and step {} (in (0, 0.5))", opt.bootstrap, opt.step);
  for (auto y : own) NE_CHECK(y >= 0 && y < C, DataError, "co-occurrence noise rate: label {} outside 0..{}", y, C - 1);
  for (std::size_t i = 0; i < counts.size(); ++i)
    NE_CHECK(std::isfinite(counts[i]) && counts[i] >= 0, DataError,
             "co-occurrence noise rate: count {} of sample {} is {} (need a finite count >= 0)", i % C, i / C, counts[i]);
  const int B = opt.bootstrap;
  const auto rep = replicates(counts, own, C, B, seed);
  const auto& pairs = rep.pairs;
  const auto& entry = rep.entry;
  const auto& rowsum = rep.rowsum;
  const std::size_t P = pairs.size(), R = B + 1;
  const double top = 0.98 * (C - 1.0) / C;
  const auto steps = static_cast<std::size_t>(std::floor(top / opt.step)) + 1;
  const double zcrit = bonferroni_z(C, opt.family_alpha);
  auto X = [&](std::size_t r, std::size_t p, double beta) {
    return entry[r * P + p] - beta * (rowsum[r * C + pairs[p].first] + rowsum[r * C + pairs[p].second]) + beta * beta;
  };
  // sd of every entry at every grid rate over the resamples (1..B)
  std::vector<double> sd(steps * P);
  for (std::size_t s = 0; s < steps; ++s) {
    const double beta = s * opt.step / (C - 1);
    for (std::size_t p = 0; p < P; ++p) {
      double mean = 0, sq = 0;
      for (std::size_t r = 1; r < R; ++r) mean += X(r, p, beta);
      mean /= B;
      for (std::size_t r = 1; r < R; ++r) sq += (X(r, p, beta) - mean) * (X(r, p, beta) - mean);
      sd[s * P + p] = std::sqrt(sq / (B - 1));
    }
  }
  // the rule with replicate r as the point: the last grid rate before the first significant entry
  auto rule = [&](std::size_t r) {
    for (std::size_t s = 0; s < steps; ++s) {
      const double beta = s * opt.step / (C - 1);
      for (std::size_t p = 0; p < P; ++p) {
        const double x = X(r, p, beta), d = sd[s * P + p];
        const bool negative = d > 0 ? x / d < -zcrit : x < 0;
        if (negative) return s == 0 ? 0.0 : (s - 1) * opt.step;
      }
    }
    return (steps - 1) * opt.step;
  };
  NoiseRateEstimate est;
  est.value = rule(0);
  est.samples = static_cast<std::int64_t>(N);
  std::vector<double> boot;
  for (std::size_t r = 1; r < R; ++r) boot.push_back(rule(r));
  // each resample adds its own sampling noise, which makes the rule stop earlier, so the
  // resamples' estimates sit below the point: their 2.5-97.5% spread is placed around the point
  // (shifted by the point minus their median), clamped to [0, top]
  const double shift = est.value - quantile(boot, 0.5);
  est.low = std::clamp(quantile(boot, 0.025) + shift, 0.0, top);
  est.high = std::clamp(quantile(boot, 0.975) + shift, 0.0, top);
  est.method = fmt::format(
      "co-occurrence test: the largest symmetric noise rate at which no class pair's deconvolved co-occurrence of "
      "(sample, neighbour) labels over the k = {} nearest neighbours (cosine, label-free embedding) is significantly "
      "negative (z < -{:.2f}: {:g}% Bonferroni over {} class pairs; sd from {} bootstrap resamples)",
      k, zcrit, 100 * opt.family_alpha, P, B);
  return est;
}

}  // namespace ne::train
