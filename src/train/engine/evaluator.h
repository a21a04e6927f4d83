#pragma once
// Evaluation of a network on a loader: scores (N x K logits, in the loader's sample order),
// top-1/top-5, per-class accuracy and the confusion matrix; files written atomically.
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/loader.h"
#include "train/engine/parallel.h"

namespace ne::train {

struct EvalResult {
  torch::Tensor scores;   // (N, K) float logits, rows in the order of `index`
  torch::Tensor index;    // (N,) split positions
  torch::Tensor labels;   // (N,) the labels evaluated against
  double top1 = 0, top5 = 0;
  std::vector<double> per_class;                    // accuracy per class (NaN-free: classes absent -> 0)
  std::vector<std::vector<std::int64_t>> confusion; // [label][pred]
  nlohmann::json to_json() const;                   // top1, top5, per_class
};

using PredictFn = std::function<torch::Tensor(const data::Batch&)>;

// Runs predict over one pass of the loader (no grad, inference mode). `against_true` picks the
// dataset's true labels, otherwise the loader's labels (e.g. noisy validation labels).
// A multi-process job (par) shares the batches and every process gets every score; cmd_eval and
// the other single-process callers pass a SingleProcess.
EvalResult evaluate(Parallel& par, data::Loader& loader, const PredictFn& predict, int num_classes, bool against_true);
EvalResult score_tensor_metrics(const torch::Tensor& scores, const torch::Tensor& labels, int num_classes);

// Writes scores.npy (N x K float32), and optionally confusion.csv.
void write_scores(const std::filesystem::path& path, const torch::Tensor& scores);
void write_confusion_csv(const std::filesystem::path& path, const EvalResult& r, const std::vector<std::string>& names);

}  // namespace ne::train
