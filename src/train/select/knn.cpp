#include <torch/torch.h>

#include "train/select/knn.h"

#include <limits>

#include "common/error.h"

namespace ne::train {

Embedding embed(data::Loader& loader, const std::function<torch::Tensor(const data::Batch&)>& features) {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> rows, idx;
  loader.start_epoch(0);
  while (auto b = loader.next()) {
    rows.push_back(features(*b).to(torch::kCPU).to(torch::kFloat));
    idx.push_back(b->index);
  }
  NE_CHECK(!rows.empty(), Error, "embed: the loader gave no batch");
  return {torch::cat(rows), torch::cat(idx)};
}

Neighbours cosine_knn(const torch::Tensor& bank, const torch::Tensor& query, int k, bool exclude_self) {
  NE_CHECK(bank.dim() == 2 && query.dim() == 2 && bank.size(1) == query.size(1), Error,
           "cosine_knn: bank {} and queries {} must be (N, D) and (M, D)", c10::str(bank.sizes()), c10::str(query.sizes()));
  NE_CHECK(!exclude_self || bank.size(0) == query.size(0), Error, "cosine_knn: exclude_self needs the queries to be the bank");
  const std::int64_t avail = bank.size(0) - (exclude_self ? 1 : 0);
  NE_CHECK(k >= 1 && k <= avail, ConfigError, "kNN: k = {} but only {} neighbours are available", k, avail);
  namespace F = torch::nn::functional;
  auto nb = F::normalize(bank.to(torch::kFloat), F::NormalizeFuncOptions().dim(1));
  auto nq = F::normalize(query.to(torch::kFloat), F::NormalizeFuncOptions().dim(1));
  std::vector<torch::Tensor> ids, sims;
  const std::int64_t chunk = 256;  // (chunk, N) similarities at a time
  for (std::int64_t s = 0; s < nq.size(0); s += chunk) {
    const auto len = std::min(chunk, nq.size(0) - s);
    auto sim = nq.narrow(0, s, len).matmul(nb.t());
    if (exclude_self) {
      auto rows = torch::arange(len, torch::kLong), cols = torch::arange(s, s + len, torch::kLong);
      sim.index_put_({rows, cols}, -std::numeric_limits<float>::infinity());
    }
    auto [v, i] = sim.sort(/*stable=*/true, /*dim=*/1, /*descending=*/true);
    ids.push_back(i.narrow(1, 0, k));
    sims.push_back(v.narrow(1, 0, k));
  }
  return {torch::cat(ids), torch::cat(sims)};
}

torch::Tensor knn_predict(const torch::Tensor& bank, const std::vector<std::int64_t>& bank_labels,
                          const torch::Tensor& query, int k, int num_classes) {
  NE_CHECK(static_cast<std::int64_t>(bank_labels.size()) == bank.size(0), Error, "knn_predict: {} labels for {} bank rows",
           bank_labels.size(), bank.size(0));
  return knn_vote(cosine_knn(bank, query, k, false), bank_labels, num_classes);
}

torch::Tensor knn_vote(const Neighbours& nn, const std::vector<std::int64_t>& bank_labels, int num_classes) {
  auto labels = torch::tensor(bank_labels, torch::kLong).index_select(0, nn.index.reshape({-1})).view(nn.index.sizes());
  auto votes = torch::zeros({nn.index.size(0), num_classes}, torch::kDouble);
  votes.scatter_add_(1, labels, (nn.similarity.to(torch::kDouble) / 0.1).exp());
  return votes.argmax(1);  // the first maximum: ties to the lower class
}

double top1(const torch::Tensor& predicted, const std::vector<std::int64_t>& truth) {
  NE_CHECK(predicted.numel() == static_cast<std::int64_t>(truth.size()), Error, "top1: {} predictions for {} labels",
           predicted.numel(), truth.size());
  if (truth.empty()) return 0.0;
  return predicted.to(torch::kLong).eq(torch::tensor(truth, torch::kLong)).sum().item<double>() / truth.size();
}

}  // namespace ne::train
