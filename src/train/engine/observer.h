#pragma once
// What the Trainer tells the outputs of a run. Observers turn each step and epoch into outputs
// (progress lines, metrics.jsonl, best checkpoints, the expert export) so that a new output
// plugs in without touching the loop. The Trainer calls them in the order they were added.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/dataset.h"
#include "data/loader.h"
#include "train/config.h"
#include "train/engine/epoch_plan.h"
#include "train/engine/process_context.h"
#include "train/engine/method.h"

namespace ne::train {

// The run as the observers see it (valid from on_start to on_finish).
struct TrainContext {
  const TrainConfig& cfg;
  std::filesystem::path run_dir;
  const data::Dataset& ds;
  const data::Split& train_split;
  Method& method;
  data::Loader* val_loader;  // null without a validation split
  data::Loader& test_loader;
  int num_classes;
  std::int64_t batches_per_epoch;
  const std::vector<std::int64_t>& train_positions;  // training-split rows trained on (no val, no repeats)
  const std::vector<std::int64_t>& train_labels;     // per training-split row: the labels learned from
  const std::vector<data::Modality>& modalities;     // what each batch carries
  const ProcessContext& process;                     // the processes of the run, who writes
  EpochPlanner& planner;                             // the per-epoch plan (an estimate may set its tau)
};

struct StepReport {
  int epoch;
  std::int64_t steps, samples;  // so far in this epoch
  double mean_loss, train_acc;  // so far in this epoch
};

struct EpochReport {
  int epoch;
  nlohmann::json line;          // the metrics line: epoch, lr, losses, accuracies, the method's epoch_info
  std::vector<double> val_acc;  // per network, against the noisy validation labels (0 without a split)
  std::vector<double> test_acc; // per network when report_test_best
};

class TrainObserver {
 public:
  virtual ~TrainObserver() = default;
  // The key of this observer's resume state in state.pt (empty: it keeps none).
  virtual std::string name() const { return ""; }
  virtual void on_start(const TrainContext&, int /*first_epoch*/) {}
  virtual void on_epoch_start(const TrainContext&, int /*epoch*/) {}
  // Before each step, on the batch the method is about to train on (only tests' FaultInjection,
  // fault_injection.h, changes it).
  virtual void before_step(const TrainContext&, int /*epoch*/, data::Batch&) {}
  virtual void on_step(const TrainContext&, const StepReport&) {}
  virtual void on_epoch_end(const TrainContext&, const EpochReport&) {}
  // After the last epoch: the result (result.json's content) may be filled in.
  virtual void on_finish(const TrainContext&, nlohmann::json& /*result*/) {}
  virtual nlohmann::json save() const { return nullptr; }
  virtual void load(const nlohmann::json&) {}
};

}  // namespace ne::train
