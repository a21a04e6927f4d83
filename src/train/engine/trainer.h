#pragma once
// The Trainer: the one epoch loop of every training method (ce, coteach, sop, the CM-MoE
// fine-tuner, NPC's generative model). It names no method: a Method (method.h) owns its
// networks and optimisers and answers the hooks the loop calls; TrainObservers (observer.h) turn
// steps and epochs into outputs. The Trainer owns data, schedule, per-epoch validation, the
// resumable train state (train_state.h) and interruption.
//
// Run directory <out>/<name>/ (written by the default observers, observers.h):
//   config.json      the fully resolved configuration
//   metrics.jsonl    one JSON object per epoch
//   log.txt          human-readable epoch lines
//   state.pt         the resume checkpoint (networks, optimizers, epoch, step, observers' state)
//   net{k}_best.pt   network k at its best validation epoch (noiseerasar classifier checkpoint)
//   net{k}_last.pt   network k after the last epoch
//   expert.pt        the chosen network (expert_checkpoint: best-val | last)
//   test_scores.npy  expert's test logits (N x K, rows in test-split order), + confusion.csv
//   val_scores.npy   expert's validation logits (rows in val_index.npy order)
//   train_index.npy  the training-split rows the networks learned from (ascending)
//   result.json      last / best-val (and test-best when asked) accuracies
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/dataset.h"
#include "train/config.h"
#include "train/engine/observer.h"
#include "train/engine/process_context.h"
#include "train/engine/method.h"

namespace ne::train {

struct RunOptions {
  bool resume = false;     // continue from state.pt
  bool overwrite = false;  // start over in an existing run directory
  // the processes the run works with (parallel null: ProcessContext::of_process(), the job this
  // process joined, else one process)
  ProcessContext context;
  // context, or (unset) the job this process joined
  ProcessContext process() const { return context.parallel ? context : ProcessContext::of_process(); }
  // installed after the default observers and Trainer::add_observer's (e.g. tests' FaultInjection,
  // fault_injection.h)
  std::vector<std::shared_ptr<TrainObserver>> observers;
};

using MethodFactory = std::function<std::unique_ptr<Method>(const TrainConfig&, const data::Dataset&, torch::Device)>;

// What to train beyond the config: the method (required: methods/factory.h's make_method makes
// the config's; run_training there trains it), the
// modalities each batch carries (default: the config's), a training subset (e.g. MoE's clean
// set), the labels the method learns from (default: the config's label file, else the truth) and
// those of the validation hold-out.
struct TrainSetup {
  MethodFactory factory;
  std::vector<data::Modality> modalities;
  std::vector<std::int64_t> subset;
  std::vector<std::int64_t> train_labels;
  // the labels the validation hold-out is drawn by (stratified) and scored against (default:
  // train_labels): a stage that trains on corrected labels keeps the run's hold-out and its labels
  // (the semi-supervised round, pipeline/pseudo_labels.h), so its accuracy there compares with the others'
  std::vector<std::int64_t> split_labels;
  bool default_outputs = true;  // the observers of observers.h (metrics, log, checkpoints, expert)
};

struct TrainOutcome {
  std::filesystem::path run_dir;
  nlohmann::json result;  // contents of result.json
  bool interrupted = false;
};

class Trainer {
 public:
  Trainer(const TrainConfig& cfg, const RunOptions& ro, TrainSetup setup = {});
  ~Trainer();
  // Observers run after the default ones, in the order added.
  void add_observer(std::shared_ptr<TrainObserver> o);
  TrainOutcome run();

 private:
  struct Run;
  void prepare(Run& r);                 // dataset, split, method, loaders, observers, resume
  void open_run_dir(Run& r);            // the refusal, the lock, config.json
  void build_method(Run& r);            // the method, its networks shared, the epoch planner
  void make_loaders(Run& r);
  void add_observers(Run& r);
  void resume(Run& r);                  // from state.pt when asked and there
  void log_start(const Run& r) const;
  bool train_epoch(Run& r, int epoch);  // false when interrupted (a checkpoint was written)
  void train_step(Run& r, int epoch, data::Batch& b);
  bool step_checkpoint(Run& r, int epoch, double seconds);  // true: interrupted
  EpochReport evaluate_epoch(Run& r, int epoch);
  void checkpoint(Run& r);

  TrainConfig cfg_;
  RunOptions ro_;
  TrainSetup setup_;
  std::vector<std::shared_ptr<TrainObserver>> extra_;
};

}  // namespace ne::train
