#pragma once
// Label-free quality readout of an encoder: embeddings of split rows and kNN top-1 on the test
// split against the training split's given labels (and its true labels, when the given labels
// are a noisy label file). Used by the pretrain run's per-epoch readout and by eval --knn.
#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/dataset.h"
#include "train/config.h"

namespace ne::train {

using FeatureFn = std::function<torch::Tensor(const torch::Tensor&)>;  // (N, C, T, V, M) -> (N, D)

// The embedding of `rows` of a split (empty: every row, in split order), un-augmented (the
// config's evaluation crop, window, feeder and modality), rows in the order given; no grad.
torch::Tensor split_embedding(const FeatureFn& features, const data::Dataset& ds, const std::string& split,
                              const TrainConfig& cfg, const std::vector<std::int64_t>& rows = {});

struct KnnReadout {
  int k = 0;
  double top1_given = 0;  // test truth predicted from the bank's given labels
  double top1_true = 0;   // the same from the bank's true labels
  bool noisy = false;     // the given labels are a noisy label file (else top1_true == top1_given)
  std::int64_t bank = 0, queries = 0;
  // {"knn_k", "knn_test_top1", "knn_test_top1_true_labels" (noisy only), "knn_bank", "knn_queries"}
  nlohmann::json to_json() const;
};

KnnReadout knn_readout(const torch::Tensor& bank, const std::vector<std::int64_t>& given,
                       const std::vector<std::int64_t>& truth, const torch::Tensor& queries,
                       const std::vector<std::int64_t>& query_truth, int k, int num_classes, bool noisy);

// The whole readout of an encoder for a config: bank = the training split's `train_rows` (empty:
// all) with `given` labels (per split row), queries = the test split.
KnnReadout encoder_knn_readout(const FeatureFn& features, const data::Dataset& ds, const TrainConfig& cfg,
                               const std::vector<std::int64_t>& train_rows, const std::vector<std::int64_t>& given, int k);

}  // namespace ne::train
