#pragma once
// Score-level ensemble: weighted sum of per-stream softmax scores (the paper's "Cross-training +
// ensemble" row; CTR-GCN's default stream weights joint/bone/motion 0.6/0.6/0.4).
#include <filesystem>
#include <vector>

#include <torch/torch.h>

#include "data/dataset.h"
#include "train/engine/evaluator.h"

namespace ne::train {

torch::Tensor load_scores(const std::filesystem::path& p, std::int64_t rows, std::int64_t cols);
// Weighted sum of softmax(scores_i); all (N, K).
torch::Tensor ensemble_scores(const std::vector<torch::Tensor>& scores, const std::vector<double>& weights);

// The stream weights that maximise the ensemble's accuracy against `labels` (the noisy
// validation labels: no test data) over the grid of weights in steps of 1/`steps` summing to 1.
// `prior` (the fixed default weights) is the first candidate and a grid point replaces it only
// when strictly more accurate (the first such point in grid order wins ties among themselves), so
// an uninformative validation split keeps the default. Returns the weights; *acc gets the accuracy.
std::vector<double> choose_ensemble_weights(const std::vector<torch::Tensor>& scores, const torch::Tensor& labels,
                                            const std::vector<double>& prior, int steps = 10, double* acc = nullptr);

// The stream weights chosen on the noisy validation split of a pipeline run: every co-teaching
// stage <root>/coteach-<modality> wrote its expert's validation logits (val_scores.npy, rows =
// val_index.npy). Fills `report` (samples, accuracy, chosen weights).
std::vector<double> choose_stream_weights(const std::filesystem::path& root, const std::vector<std::string>& modalities,
                                          const data::Dataset& ds, const std::string& labels,
                                          const std::vector<double>& prior, nlohmann::json& report);

}  // namespace ne::train
