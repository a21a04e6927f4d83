#pragma once
// Score-level ensemble: weighted sum of per-stream softmax scores (the paper's "Cross-training +
// ensemble" row; CTR-GCN's default stream weights joint/bone/motion 0.6/0.6/0.4).
#include <filesystem>
#include <vector>

#include <torch/torch.h>

#include "train/evaluator.h"

namespace ne::train {

torch::Tensor load_scores(const std::filesystem::path& p, std::int64_t rows, std::int64_t cols);
// Weighted sum of softmax(scores_i); all (N, K).
torch::Tensor ensemble_scores(const std::vector<torch::Tensor>& scores, const std::vector<double>& weights);

}  // namespace ne::train
