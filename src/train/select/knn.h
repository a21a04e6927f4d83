#pragma once
// k-nearest neighbours in an embedding, by cosine similarity: the label-free readout of a
// pretrained encoder (eval --knn, the pretrain run's per-epoch kNN top-1) and the neighbourhoods
// of the kNN label agreement (select/knn_agreement.h).
#include <torch/torch.h>

#include <functional>
#include <vector>

#include "data/loader.h"

namespace ne::train {

struct Embedding {
  torch::Tensor features;  // (N, D) float, rows in the loader's order
  torch::Tensor index;     // (N,) long: split positions
};
// One pass of the loader through `features` (no grad); the caller sets eval mode.
Embedding embed(data::Loader& loader, const std::function<torch::Tensor(const data::Batch&)>& features);

struct Neighbours {
  torch::Tensor index;       // (M, k) long: rows of the bank, most similar first
  torch::Tensor similarity;  // (M, k) float: cosine similarities
};
// The k most cosine-similar bank rows of every query row. exclude_self (query == bank): a row is
// never its own neighbour. Ties go to the lower bank row (a stable order, the same on every run).
Neighbours cosine_knn(const torch::Tensor& bank, const torch::Tensor& query, int k, bool exclude_self);

// kNN classification: each query's k nearest bank rows vote for their labels with weight
// exp(similarity / 0.1) (the weighted vote of the instance-discrimination kNN monitor of
// InstDisc / MoCo: closer neighbours count more, so a wrong label far out in the neighbourhood
// weighs less than plain majority would give it); the class with the largest sum wins, ties to the
// lower class. Returns (M,) long.
// The weighted vote of knn_predict over neighbours found already (nn: of each query in the bank).
torch::Tensor knn_vote(const Neighbours& nn, const std::vector<std::int64_t>& bank_labels, int num_classes);
torch::Tensor knn_predict(const torch::Tensor& bank, const std::vector<std::int64_t>& bank_labels,
                          const torch::Tensor& query, int k, int num_classes);
// Share of predictions equal to the truth.
double top1(const torch::Tensor& predicted, const std::vector<std::int64_t>& truth);

}  // namespace ne::train
