#include "noise/noise.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "common/error.h"
#include "common/rng.h"

namespace ne::noise {

NoiseType parse_noise_type(const std::string& s) {
  if (s == "symmetric" || s == "sym") return NoiseType::symmetric;
  if (s == "asymmetric" || s == "asym") return NoiseType::asymmetric;
  if (s == "instance" || s == "idn") return NoiseType::instance;
  throw ConfigError(fmt::format("unknown noise type '{}' (valid: symmetric, asymmetric, instance)", s));
}

const char* noise_type_name(NoiseType t) {
  switch (t) {
    case NoiseType::symmetric: return "symmetric";
    case NoiseType::asymmetric: return "asymmetric";
    case NoiseType::instance: return "instance";
  }
  return "?";
}

void to_json(nlohmann::json& j, NoiseType t) { j = noise_type_name(t); }
void from_json(const nlohmann::json& j, NoiseType& t) { t = parse_noise_type(j.get<std::string>()); }

void NoiseOptions::validate(int K) const {
  NE_CHECK(ratio >= 0.0 && ratio < 1.0, ConfigError, "noise ratio must be in [0, 1), got {}", ratio);
  NE_CHECK(K >= 2, ConfigError, "noise needs at least 2 classes");
  NE_CHECK(variant == "exact" || variant == "uniform-all", ConfigError,
           "unknown symmetric variant '{}' (valid: exact, uniform-all)", variant);
  NE_CHECK(variant != "uniform-all" || ratio * K / (K - 1) <= 1.0, ConfigError,
           "uniform-all needs ratio <= (K-1)/K = {:.3f}", (K - 1.0) / K);
  NE_CHECK(partner_prob >= 0.0 && partner_prob <= 1.0, ConfigError, "partner probability q must be in [0, 1]");
  NE_CHECK(type != NoiseType::asymmetric || K >= 3 || partner_prob == 1.0, ConfigError,
           "asymmetric noise with q < 1 needs at least 3 classes");
  if (!partners.empty()) {
    NE_CHECK(static_cast<int>(partners.size()) == K, ConfigError, "partner map has {} entries for {} classes",
             partners.size(), K);
    for (int c = 0; c < K; ++c)
      NE_CHECK(partners[c] >= 0 && partners[c] < K && partners[c] != c, ConfigError,
               "partner of class {} is {}: must be another class in 0..{}", c, partners[c], K - 1);
  }
  NE_CHECK(instance_sd >= 0.0, ConfigError, "instance sd must be >= 0");
}

NoiseResult summarise(const std::vector<std::int64_t>& truth, const std::vector<std::int64_t>& noisy, int K) {
  NE_CHECK(truth.size() == noisy.size(), Error, "label vectors differ in length ({} vs {})", truth.size(), noisy.size());
  NoiseResult r;
  r.labels = noisy;
  r.transitions.assign(K, std::vector<std::int64_t>(K, 0));
  for (std::size_t i = 0; i < truth.size(); ++i) {
    r.transitions[truth[i]][noisy[i]]++;
    r.flipped += truth[i] != noisy[i];
  }
  r.realised_rate = truth.empty() ? 0.0 : static_cast<double>(r.flipped) / truth.size();
  return r;
}

namespace {
std::vector<std::int64_t> choose_exact(std::int64_t N, double ratio, Rng& rng) {
  std::vector<std::int64_t> idx(N);
  std::iota(idx.begin(), idx.end(), 0);
  rng.shuffle(idx);
  idx.resize(static_cast<std::size_t>(std::floor(N * ratio + 1e-9)));
  return idx;
}
}  // namespace

NoiseResult inject_symmetric(const std::vector<std::int64_t>& y, int K, double ratio, std::uint64_t seed,
                             const std::string& variant) {
  Rng rng(seed);
  std::vector<std::int64_t> out = y;
  const std::int64_t N = static_cast<std::int64_t>(y.size());
  if (variant == "exact") {
    for (auto i : choose_exact(N, ratio, rng)) {
      std::int64_t k = rng.randint(K - 1);  // one of the K-1 other classes
      out[i] = k >= y[i] ? k + 1 : k;
    }
  } else {
    const double p = ratio * K / (K - 1.0);
    for (std::int64_t i = 0; i < N; ++i)
      if (rng.uniform() < p) out[i] = rng.randint(K);
  }
  return summarise(y, out, K);
}

std::vector<int> cyclic_partners(int K) {
  std::vector<int> p(K);
  for (int c = 0; c < K; ++c) p[c] = (c + 1) % K;
  return p;
}

std::vector<int> partners_from_confusion(const std::vector<std::vector<std::int64_t>>& cm) {
  const int K = static_cast<int>(cm.size());
  auto p = cyclic_partners(K);
  for (int c = 0; c < K; ++c) {
    std::int64_t best = 0;
    for (int d = 0; d < K; ++d)
      if (d != c && cm[c][d] > best) {
        best = cm[c][d];
        p[c] = d;
      }
  }
  return p;
}

NoiseResult inject_asymmetric(const std::vector<std::int64_t>& y, int K, double ratio, double q,
                              const std::vector<int>& partners_in, std::uint64_t seed) {
  const auto partners = partners_in.empty() ? cyclic_partners(K) : partners_in;
  Rng rng(seed);
  std::vector<std::int64_t> out = y;
  for (auto i : choose_exact(static_cast<std::int64_t>(y.size()), ratio, rng)) {
    const std::int64_t c = y[i], partner = partners[c];
    if (rng.uniform() < q || K < 3) {
      out[i] = partner;
    } else {  // uniformly one of the K-2 classes that are neither c nor partner(c)
      std::int64_t k = rng.randint(K - 2);
      const std::int64_t lo = std::min(c, partner), hi = std::max(c, partner);
      if (k >= lo) ++k;
      if (k >= hi) ++k;
      out[i] = k;
    }
  }
  return summarise(y, out, K);
}

NoiseResult inject_instance(const std::vector<std::int64_t>& y, int K, double ratio, double sd,
                            const std::vector<float>& features, int D, std::uint64_t seed) {
  const std::int64_t N = static_cast<std::int64_t>(y.size());
  NE_CHECK(D > 0 && static_cast<std::int64_t>(features.size()) == N * D, Error,
           "instance noise needs an (N={}, D) feature matrix, got {} values for D={}", N, features.size(), D);
  Rng rng(seed);
  // z-score each feature dimension over the training set
  std::vector<double> mean(D, 0.0), inv(D, 0.0);
  for (std::int64_t i = 0; i < N; ++i)
    for (int d = 0; d < D; ++d) mean[d] += features[i * D + d];
  for (int d = 0; d < D; ++d) mean[d] /= std::max<std::int64_t>(1, N);
  for (std::int64_t i = 0; i < N; ++i)
    for (int d = 0; d < D; ++d) inv[d] += std::pow(features[i * D + d] - mean[d], 2);
  for (int d = 0; d < D; ++d) {
    double s = std::sqrt(inv[d] / std::max<std::int64_t>(1, N));
    inv[d] = s > 1e-12 ? 1.0 / s : 0.0;
  }
  // W: (K, D, K) standard normal
  std::vector<double> W(static_cast<std::size_t>(K) * D * K);
  for (auto& w : W) w = rng.normal();
  std::vector<std::int64_t> out = y;
  std::vector<double> logits(K);
  const double scale = 1.0 / std::sqrt(static_cast<double>(D));
  for (std::int64_t i = 0; i < N; ++i) {
    double qi;  // truncated normal on [0, 1] by rejection (resample until inside)
    int tries = 0;
    do qi = ratio + sd * rng.normal();
    while ((qi < 0.0 || qi > 1.0) && ++tries < 1000);
    qi = std::clamp(qi, 0.0, 1.0);
    const std::int64_t c = y[i];
    std::fill(logits.begin(), logits.end(), 0.0);
    const double* Wc = W.data() + static_cast<std::size_t>(c) * D * K;
    for (int d = 0; d < D; ++d) {
      const double f = (features[i * D + d] - mean[d]) * inv[d] * scale;
      if (f == 0.0) continue;
      for (int k = 0; k < K; ++k) logits[k] += f * Wc[d * K + k];
    }
    double mx = -1e300;
    for (int k = 0; k < K; ++k)
      if (k != c) mx = std::max(mx, logits[k]);
    double z = 0;
    for (int k = 0; k < K; ++k) z += k == c ? 0.0 : std::exp(logits[k] - mx);
    double u = rng.uniform(), acc = 1.0 - qi;  // stay with probability 1 - q_i
    if (u < acc) continue;
    for (int k = 0; k < K; ++k) {
      if (k == c) continue;
      acc += qi * std::exp(logits[k] - mx) / z;
      if (u < acc) {
        out[i] = k;
        break;
      }
    }
  }
  return summarise(y, out, K);
}

NoiseResult inject(const std::vector<std::int64_t>& labels, int K, const NoiseOptions& o,
                   const std::vector<float>* features, int D) {
  o.validate(K);
  for (auto v : labels) NE_CHECK(v >= 0 && v < K, DataError, "true label {} not in 0..{}", v, K - 1);
  switch (o.type) {
    case NoiseType::symmetric: return inject_symmetric(labels, K, o.ratio, o.seed, o.variant);
    case NoiseType::asymmetric: return inject_asymmetric(labels, K, o.ratio, o.partner_prob, o.partners, o.seed);
    case NoiseType::instance:
      NE_CHECK(features != nullptr, Error, "instance noise needs per-sample features");
      return inject_instance(labels, K, o.ratio, o.instance_sd, *features, D, o.seed);
  }
  throw Error("unknown noise type");
}

}  // namespace ne::noise
