#include "train/select/noise_rate.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <tuple>
#include <utility>

#include "common/error.h"

namespace ne::train {
namespace {

constexpr double kPi = 3.14159265358979323846;

double log_normal(double x, double mean, double var) { return -0.5 * (std::log(2 * kPi * var) + (x - mean) * (x - mean) / var); }


std::vector<double> normalised(const std::vector<double>& x) {
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  const double span = *hi - *lo;
  std::vector<double> y(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) y[i] = span > 0 ? (x[i] - *lo) / span : 0.0;
  return y;
}

}  // namespace

double LossMixture::noisy_posterior(double x) const {
  const double a = std::log(weight[0]) + log_normal(x, mean[0], var[0]);
  const double b = std::log(weight[1]) + log_normal(x, mean[1], var[1]);
  const double m = std::max(a, b);
  return std::exp(b - m) / (std::exp(a - m) + std::exp(b - m));
}

LossMixture fit_two_gaussians(const std::vector<double>& x, int max_iter, double tol, double reg) {
  NE_CHECK(x.size() >= 2, ConfigError, "noise-rate estimate: need at least 2 samples, got {}", x.size());
  for (double v : x) NE_CHECK(std::isfinite(v), Error, "noise-rate estimate: a loss is not finite ({})", v);
  const auto n = static_cast<double>(x.size());
  double mu = 0, s2 = 0;
  for (double v : x) mu += v / n;
  for (double v : x) s2 += (v - mu) * (v - mu) / n;
  LossMixture m;
  // start from the quartiles: one component per half of the losses
  m.mean[0] = quantile(x, 0.25);
  m.mean[1] = quantile(x, 0.75);
  m.var[0] = m.var[1] = s2 / 4 + reg;
  std::vector<double> r(x.size());  // responsibility of component 1
  double prev = -INFINITY;
  for (m.iterations = 1; m.iterations <= max_iter; ++m.iterations) {
    double ll = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double a = std::log(m.weight[0]) + log_normal(x[i], m.mean[0], m.var[0]);
      const double b = std::log(m.weight[1]) + log_normal(x[i], m.mean[1], m.var[1]);
      const double mx = std::max(a, b);
      const double lse = mx + std::log(std::exp(a - mx) + std::exp(b - mx));
      r[i] = std::exp(b - lse);
      ll += lse;
    }
    double w1 = 0;
    for (double v : r) w1 += v;
    w1 = std::clamp(w1, 1e-9, n - 1e-9);
    const double w0 = n - w1;
    double m0 = 0, m1 = 0;
    for (std::size_t i = 0; i < x.size(); ++i) m0 += (1 - r[i]) * x[i], m1 += r[i] * x[i];
    m0 /= w0, m1 /= w1;
    double v0 = 0, v1 = 0;
    for (std::size_t i = 0; i < x.size(); ++i)
      v0 += (1 - r[i]) * (x[i] - m0) * (x[i] - m0), v1 += r[i] * (x[i] - m1) * (x[i] - m1);
    m.mean[0] = m0, m.mean[1] = m1;
    m.var[0] = v0 / w0 + reg, m.var[1] = v1 / w1 + reg;
    m.weight[0] = w0 / n, m.weight[1] = w1 / n;
    if (std::abs(ll - prev) < tol * n) break;
    prev = ll;
  }
  m.iterations = std::min(m.iterations, max_iter);
  if (m.mean[0] > m.mean[1]) {
    std::swap(m.mean[0], m.mean[1]);
    std::swap(m.var[0], m.var[1]);
    std::swap(m.weight[0], m.weight[1]);
  }
  return m;
}

nlohmann::json NoiseRateEstimate::to_json() const {
  nlohmann::json j = {{"value", value}, {"low", low}, {"high", high}, {"samples", samples}, {"method", method}};
  if (has_mixture)
    j["mixture"] = {{"mean", {mixture.mean[0], mixture.mean[1]}},
                    {"var", {mixture.var[0], mixture.var[1]}},
                    {"weight", {mixture.weight[0], mixture.weight[1]}},
                    {"iterations", mixture.iterations}};
  return j;
}

ConfidentJoint confident_joint(const std::vector<float>& probs, const std::vector<std::int64_t>& given, int K) {
  const auto N = static_cast<std::int64_t>(given.size());
  NE_CHECK(static_cast<std::int64_t>(probs.size()) == N * K, Error, "confident joint: {} probabilities for {} x {}",
           probs.size(), N, K);
  ConfidentJoint cj;
  cj.thresholds.assign(K, 0.0);
  std::vector<std::int64_t> count(K, 0);
  for (std::int64_t i = 0; i < N; ++i) {
    NE_CHECK(given[i] >= 0 && given[i] < K, DataError, "confident joint: label {} of sample {} outside [0, {})", given[i], i, K);
    cj.thresholds[given[i]] += probs[i * K + given[i]];
    ++count[given[i]];
  }
  for (int j = 0; j < K; ++j) cj.thresholds[j] = count[j] ? cj.thresholds[j] / count[j] : 1.0;
  cj.confident.assign(N, -1);
  for (std::int64_t i = 0; i < N; ++i) {
    std::int64_t best = -1;
    for (int j = 0; j < K; ++j)
      if (probs[i * K + j] >= cj.thresholds[j] && (best < 0 || probs[i * K + j] > probs[i * K + best])) best = j;
    cj.confident[i] = best;
  }
  return cj;
}

namespace {
double calibrated_off_diagonal(const std::vector<float>& probs, const std::vector<std::int64_t>& given, int K) {
  const auto cj = confident_joint(probs, given, K);
  std::vector<double> n(K, 0), c(K, 0), off(K, 0);
  for (std::size_t i = 0; i < given.size(); ++i) {
    ++n[given[i]];
    if (cj.confident[i] < 0) continue;
    ++c[given[i]];
    off[given[i]] += cj.confident[i] != given[i];
  }
  double noisy = 0;
  for (int j = 0; j < K; ++j)
    if (c[j] > 0) noisy += n[j] * off[j] / c[j];
  return noisy / std::max<std::size_t>(1, given.size());
}
}  // namespace

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::pair<double, double> bootstrap_interval(std::size_t n, std::uint64_t seed, int bootstrap, double value,
                                             const std::function<double(const std::vector<std::size_t>&)>& stat) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  std::vector<std::size_t> rows(n);
  std::vector<double> boot;
  for (int b = 0; b < bootstrap; ++b) {
    for (auto& r : rows) r = pick(rng);
    boot.push_back(stat(rows));
  }
  if (boot.empty()) return {value, value};
  return {quantile(boot, 0.025), quantile(boot, 0.975)};
}

NoiseRateEstimate estimate_noise_rate_confident(const std::vector<float>& probs, const std::vector<std::int64_t>& given,
                                                int K, std::uint64_t seed, int bootstrap) {
  NE_CHECK(given.size() >= 2, ConfigError, "noise-rate estimate: need at least 2 samples, got {}", given.size());
  for (std::size_t i = 0; i < probs.size(); ++i)
    NE_CHECK(std::isfinite(probs[i]), Error, "noise-rate estimate: probability {} is not finite", i);
  NoiseRateEstimate e;
  e.method = "confident learning: calibrated confident joint of the networks' mean class probabilities "
             "(cleanlab estimate_joint); bootstrap 95% interval";
  e.samples = static_cast<std::int64_t>(given.size());
  e.value = calibrated_off_diagonal(probs, given, K);
  std::vector<float> bp(probs.size());
  std::vector<std::int64_t> bg(given.size());
  std::tie(e.low, e.high) = bootstrap_interval(given.size(), seed, bootstrap, e.value, [&](const auto& rows) {
    for (std::size_t i = 0; i < rows.size(); ++i) {
      bg[i] = given[rows[i]];
      std::copy(probs.begin() + rows[i] * K, probs.begin() + (rows[i] + 1) * K, bp.begin() + i * K);
    }
    return calibrated_off_diagonal(bp, bg, K);
  });
  return e;
}

NoiseRateEstimate estimate_noise_rate(const std::vector<double>& losses, std::uint64_t seed, int bootstrap) {
  NoiseRateEstimate e;
  for (std::size_t i = 0; i < losses.size(); ++i)
    NE_CHECK(std::isfinite(losses[i]), Error, "noise-rate estimate: the loss of sample {} is not finite ({})", i, losses[i]);
  const auto x = normalised(losses);
  e.samples = static_cast<std::int64_t>(x.size());
  e.method = "two-component Gaussian mixture on min-max normalised training losses (DivideMix); bootstrap 95% interval";
  e.has_mixture = true;
  e.mixture = fit_two_gaussians(x);
  e.value = e.mixture.weight[1];
  std::vector<double> s(x.size());
  std::tie(e.low, e.high) = bootstrap_interval(x.size(), seed, bootstrap, e.value, [&](const auto& rows) {
    for (std::size_t i = 0; i < rows.size(); ++i) s[i] = x[rows[i]];
    return fit_two_gaussians(s).weight[1];
  });
  return e;
}

}  // namespace ne::train
