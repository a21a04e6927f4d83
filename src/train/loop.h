#pragma once
// The one training loop: epochs x batches with a pluggable Method, LR schedule, validation-based
// model selection, optional test evaluation, atomic checkpoints with exact resume, metrics.
//
// Run directory <out>/<name>/:
//   config.json      the fully resolved configuration
//   metrics.jsonl    one JSON object per epoch
//   log.txt          human-readable epoch lines
//   state.pt         the resume checkpoint (networks, optimizers, epoch, step, best metrics)
//   net{k}_best.pt   network k at its best validation epoch (noiseerasar classifier checkpoint)
//   net{k}_last.pt   network k after the last epoch
//   expert.pt        the network with the best validation accuracy, at its best epoch
//   test_scores.npy  expert's test logits (N x K, rows in test-split order), + confusion.csv
//   result.json      last / best-val (and test-best when asked) accuracies
#include <filesystem>
#include <functional>
#include <memory>

#include <nlohmann/json.hpp>

#include "data/dataset.h"
#include "train/config.h"
#include "train/method.h"

namespace ne::train {

struct RunOptions {
  bool resume = false;     // continue from state.pt
  bool overwrite = false;  // start over in an existing run directory
  std::int64_t abort_after_steps = 0;  // testing crash recovery: SIGKILL itself after this many steps
};

// Builds the method for a config (ce / coteach / sop) on a dataset; used by run_training.
using MethodFactory = std::function<std::unique_ptr<Method>(const TrainConfig&, const data::Dataset&, torch::Device)>;

struct TrainOutcome {
  std::filesystem::path run_dir;
  nlohmann::json result;  // contents of result.json
  bool interrupted = false;
};

TrainOutcome run_training(const TrainConfig& cfg, const RunOptions& ro);
// The same loop with a custom method (MoE fine-tuning) and loader modalities.
TrainOutcome run_training_with(const TrainConfig& cfg, const RunOptions& ro, const MethodFactory& factory,
                               const std::vector<data::Modality>& modalities, const std::vector<std::int64_t>& subset);

torch::Device parse_device(const std::string& s);  // throws ConfigError when CUDA is absent
// The noise ratio recorded in labels/<name>.json (0 when clean).
double label_noise_ratio(const data::Dataset& ds, const std::string& labels);
data::LoaderOptions loader_options(const TrainConfig& cfg, bool train, std::vector<data::Modality> modalities);

}  // namespace ne::train
