#include <torch/torch.h>

#include "train/select/knn_agreement.h"

#include <algorithm>


#include <tuple>

#include "common/error.h"
#include "common/npy.h"
#include "train/select/knn.h"

namespace ne::train {

namespace {
// (N, k) given labels of every sample's k nearest neighbours (itself excluded)
torch::Tensor neighbour_labels(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int k) {
  NE_CHECK(emb.dim() == 2 && emb.size(0) == static_cast<std::int64_t>(labels.size()), Error,
           "kNN agreement: an (N, D) embedding for N = {} labels, got {}", labels.size(), c10::str(emb.sizes()));
  const auto nn = cosine_knn(emb, emb, k, true);
  return torch::tensor(labels, torch::kLong).index_select(0, nn.index.reshape({-1})).view(nn.index.sizes());
}
}  // namespace

std::vector<float> knn_label_agreement(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int k) {
  auto nl = neighbour_labels(emb, labels, k);
  auto own = torch::tensor(labels, torch::kLong).unsqueeze(1);
  auto share = nl.eq(own).to(torch::kFloat).mean(1).contiguous();
  return {share.data_ptr<float>(), share.data_ptr<float>() + share.numel()};
}

torch::Tensor knn_label_counts(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int k, int num_classes) {
  for (auto y : labels)
    NE_CHECK(y >= 0 && y < num_classes, DataError, "kNN agreement: label {} outside 0..{}", y, num_classes - 1);
  auto nl = neighbour_labels(emb, labels, k);
  auto counts = torch::zeros({nl.size(0), num_classes}, torch::kFloat);
  return counts.scatter_add_(1, nl, torch::ones(nl.sizes(), torch::kFloat));
}

std::vector<float> knn_label_distribution(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int k,
                                          int num_classes) {
  auto dist = (knn_label_counts(emb, labels, k, num_classes) / static_cast<float>(k)).contiguous();
  return {dist.data_ptr<float>(), dist.data_ptr<float>() + dist.numel()};
}

torch::Tensor dawid_skene_clean_posterior(const torch::Tensor& counts, const torch::Tensor& own, int max_iter) {
  const auto C = counts.size(1);
  auto obs = counts.to(torch::kDouble) + torch::one_hot(own, C).to(torch::kDouble);  // every label seen at a sample
  // start: the majority of the labels seen (ties shared)
  auto w = obs.eq(std::get<0>(obs.max(1, true))).to(torch::kDouble);
  w = w / w.sum(1, true);
  for (int it = 0; it < max_iter; ++it) {
    auto prior = w.mean(0) + 1e-12;
    auto T = w.t().matmul(obs) + 1e-6;  // (true, observed)
    T = T / T.sum(1, true);
    auto next = torch::softmax(obs.matmul(T.log().t()) + prior.log(), 1);
    const double change = (next - w).abs().max().item<double>();
    w = next;
    if (change < 1e-9) break;
  }
  return w.gather(1, own.unsqueeze(1)).squeeze(1);
}

std::vector<float> knn_clean_posterior(const torch::Tensor& emb, const std::vector<std::int64_t>& labels,
                                       int num_classes, int k) {
  auto p = dawid_skene_clean_posterior(knn_label_counts(emb, labels, k, num_classes), torch::tensor(labels, torch::kLong))
               .to(torch::kFloat)
               .contiguous();
  return {p.data_ptr<float>(), p.data_ptr<float>() + p.numel()};
}

NoiseRateEstimate estimate_noise_rate_knn(const torch::Tensor& emb, const std::vector<std::int64_t>& labels,
                                          int num_classes, int k, std::uint64_t seed, int bootstrap) {
  return estimate_noise_rate_counts(knn_label_counts(emb, labels, k, num_classes), labels, k, seed, bootstrap);
}

NoiseRateEstimate estimate_noise_rate_counts(const torch::Tensor& counts, const std::vector<std::int64_t>& labels, int k,
                                             std::uint64_t seed, int bootstrap) {
  const auto N = static_cast<std::int64_t>(labels.size());
  auto own = torch::tensor(labels, torch::kLong);
  NoiseRateEstimate est;
  auto rate = [](const torch::Tensor& c, const torch::Tensor& o) { return 1.0 - dawid_skene_clean_posterior(c, o).mean().item<double>(); };
  est.value = rate(counts, own);
  est.samples = N;
  est.method = fmt::format("Dawid-Skene EM on the labels of each sample's k = {} nearest neighbours (cosine, label-free "
                           "embedding), {} bootstrap resamples", k, bootstrap);
  std::tie(est.low, est.high) = bootstrap_interval(N, seed, bootstrap, est.value, [&](const std::vector<std::size_t>& rows) {
    auto idx = torch::tensor(std::vector<std::int64_t>(rows.begin(), rows.end()), torch::kLong);
    return rate(counts.index_select(0, idx), own.index_select(0, idx));
  });
  return est;
}

double deconvolution_noise_rate(const torch::Tensor& counts, const torch::Tensor& own, double quantile) {
  const auto C = counts.size(1);
  // M[a][b]: the share of (sample, neighbour) pairs whose labels are (a, b), symmetrised
  auto M = torch::zeros({C, C}, torch::kDouble).index_add_(0, own, counts.to(torch::kDouble));
  M = M / M.sum().clamp_min(1e-12);
  M = 0.5 * (M + M.t());
  const auto off = 1 - torch::eye(C, torch::kDouble);
  const auto J = torch::ones({C, C}, torch::kDouble), I = torch::eye(C, torch::kDouble);
  const auto n_off = C * (C - 1);
  const auto q = std::max<std::int64_t>(1, static_cast<std::int64_t>(quantile * n_off));
  // the score of a rate: the q-th smallest off-diagonal entry of T^-1 M T^-1 (the joint of the
  // pairs' true classes if the rate is right), relative to the mean entry; an order statistic, not
  // the mean of the q smallest, which sampling noise drags below 0 before the true rate
  auto score = [&](double r) {
    const double beta = r / (C - 1), alpha = 1 - r * C / (C - 1.0);
    const auto A = (I - beta * J) / alpha;
    const auto X = A.mm(M).mm(A);
    auto vals = X.masked_select(off.to(torch::kBool));
    return std::get<0>(vals.sort())[q - 1].item<double>() * C * C;
  };
  const double top = 0.98 * (C - 1.0) / C;
  // the score falls as r grows past the truth: the largest r with score >= 0, by bisection
  double lo = 0, hi = top;
  if (score(0) < 0) return 0.0;
  if (score(top) >= 0) return top;
  for (int it = 0; it < 50; ++it) {
    const double mid = 0.5 * (lo + hi);
    (score(mid) >= 0 ? lo : hi) = mid;
  }
  return lo;
}

// P(a clean sample's value > a mislabelled one's), ties half: how well `v` separates them.
double separation_auc(const std::vector<float>& v, const std::vector<std::int64_t>& given,
                      const std::vector<std::int64_t>& truth) {
  std::vector<float> clean, noisy;
  for (std::size_t i = 0; i < v.size(); ++i) (given[i] == truth[i] ? clean : noisy).push_back(v[i]);
  if (clean.empty() || noisy.empty()) return 0.5;
  std::sort(noisy.begin(), noisy.end());
  double s = 0;
  for (float c : clean) {
    const auto lo = std::lower_bound(noisy.begin(), noisy.end(), c), hi = std::upper_bound(noisy.begin(), noisy.end(), c);
    s += (lo - noisy.begin()) + 0.5 * (hi - lo);
  }
  return s / (double(clean.size()) * noisy.size());
}

void write_knn_agreement(const std::filesystem::path& path, const std::vector<float>& agreement) {
  npy::save(path, agreement);
}

}  // namespace ne::train
