#pragma once
// A training method is a strategy of the Trainer (engine/trainer.h): it owns its networks and
// optimisers and answers the hooks the loop calls; the loop owns data, schedule, evaluation,
// checkpoints and outputs, and names no method.
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/loader.h"
#include "models/classifier.h"
#include "train/engine/epoch_plan.h"
#include "train/engine/loss_scaler.h"
#include "train/engine/parallel.h"

namespace ne::train {

class PairExecutor;  // engine/pair_exec.h
struct TrainContext;  // engine/observer.h
class TrainObserver;  // engine/observer.h

// What one optimisation step reports (summed over the batch; the loop averages). Anything
// method-specific (co-teaching's kept samples, SOP's u and v) the method keeps itself and
// reports through epoch_info().
struct StepStats {
  double loss = 0.0;
  std::int64_t samples = 0;
  std::int64_t correct = 0;  // argmax == training (noisy) label, first network
  bool skipped = false;      // the loss (or, when skipping, a gradient) was not finite: nothing was updated
};

class Method {
 public:
  virtual ~Method() = default;
  virtual std::string name() const = 0;
  // Networks that the loop evaluates (co-teaching: 2) and checkpoints.
  virtual int num_nets() const = 0;
  virtual torch::nn::Module& net_module(int k) = 0;
  // Logits (or log-probabilities) of network k for an un-augmented batch, in eval mode.
  virtual torch::Tensor predict(const data::Batch& b, int k) = 0;
  // What the method needs from the training loader (e.g. SOP+'s second view, NPC's last batch).
  virtual void adjust_train_loader(data::LoaderOptions&) const {}
  // Once per epoch before its first step: the epoch's plan (learning rate, Adam beta1,
  // co-teaching's forget rate; engine/epoch_plan.h), and epoch-level state.
  virtual void begin_epoch(const EpochPlan& plan) = 0;
  // When an epoch starts from its first batch (not when a run resumes inside it): clear the
  // statistics epoch_info() reports.
  virtual void reset_epoch_stats() {}
  // For per-iteration schedules.
  virtual void set_lr(double lr) = 0;
  virtual StepStats train_step(const data::Batch& b, int epoch) = 0;
  virtual void set_train(bool train) = 0;
  // Optimizer states, per-sample state and the epoch's statistics, for exact resume.
  virtual void save(torch::serialize::OutputArchive& ar) = 0;
  virtual void load(torch::serialize::InputArchive& ar) = 0;
  // Whether the method needs the training labels' noise rate (co-teaching's tau): the Trainer then
  // plans its forget rate from it (EpochPlan; method.forget_rate "auto": the estimate of
  // select/noise_rate_observer.h from the epoch after the warm-up).
  virtual bool uses_noise_rate() const { return false; }
  // Observers the method needs beside the run's outputs (co-teaching with method.forget_rate
  // "auto": select/noise_rate_observer.h's estimate); the Trainer adds them after the defaults.
  virtual std::vector<std::shared_ptr<TrainObserver>> observers() const { return {}; }
  // Multi-process jobs: sums the epoch's statistics over the processes (p.allreduce_sum) before
  // epoch_info() reports them, so the metrics describe the global batch.
  virtual void reduce_epoch_stats(Parallel& /*p*/) {}
  // Extra per-epoch metrics (e.g. co-teaching's forget rate and kept-set precision).
  virtual nlohmann::json epoch_info(int /*epoch*/) const { return nlohmann::json::object(); }
  // Writes network k as a deployable checkpoint / restores it in place from one.
  virtual void export_net(int k, const std::filesystem::path& path) = 0;
  virtual void restore_net(int k, const std::filesystem::path& path) = 0;
  // --nan-policy skip-batch: backward_and_step() also leaves everything untouched when a gradient
  // is not finite (with stop, the loop ends the run at the first non-finite loss).
  void set_skip_non_finite(bool on) { skip_non_finite_ = on; }
  // The processes the method's steps work with (the Trainer sets its run's ProcessContext; unset:
  // one process).
  virtual void set_parallel(std::shared_ptr<Parallel> p) { parallel_ = std::move(p); }
  Parallel& parallel() const { return *parallel_; }
  // fp16 training (the Trainer sets one for precision fp16; null: none): backward_and_step then
  // back-propagates the scaled loss, unscales the gradients, and on an overflow skips the step
  // (no weight, no optimiser state changes) and backs the scale off, which is fp16's normal
  // course, not a non-finite batch of --nan-policy.
  void set_loss_scaler(std::shared_ptr<LossScaler> s) { scaler_ = std::move(s); }
  // Methods that train a pair of networks (co-teaching) may run the two side by side on two
  // threads (engine/pair_exec.h: the numbers stay bit-identical). Returns whether this method has
  // such a pair; the others ignore the call.
  virtual bool set_parallel_nets(bool) { return false; }
  // Methods that learn an embedding without labels (pretraining: methods/moco.h) have no
  // classifier to validate: the loop then reports readout() each epoch instead of validation
  // accuracy, and the run's outputs are engine/observers.h's label_free_observers() (encoder.pt)
  // instead of the classifier checkpoints. predict() returns the embedding then.
  virtual bool label_free() const { return false; }
  // Extra per-epoch metrics of a label-free method (e.g. a kNN readout), after the epoch's steps,
  // in eval mode; must not change any weight.
  virtual nlohmann::json readout(const TrainContext&, int /*epoch*/) { return nlohmann::json::object(); }

 protected:
  // The end of every train_step: clears the optimisers' gradients, then, when the loss is finite,
  // back-propagates it, averages the gradients over the processes of a multi-process job
  // (parallel(); every process's loss is its local batch's mean) and steps every optimiser. A non-finite loss (or, with skipping on, a
  // non-finite gradient) changes no weight and no optimiser state. Returns false then.
  // local_backward, when given, replaces loss.backward() in a single process (e.g. back-propagating
  // parts of the graph on two threads); multi-process jobs and a loss scaler always take loss's
  // one backward.
  bool backward_and_step(const torch::Tensor& loss, std::initializer_list<torch::optim::Optimizer*> opts,
                         const std::function<void()>& local_backward = {});
  // The same for two networks whose losses share no graph: loss0 + loss1 as above, but with a
  // parallel executor each loss back-propagates on its own thread (gradients bit-identical to the
  // summed backward).
  bool backward_and_step_pair(const torch::Tensor& loss0, torch::optim::Optimizer& opt0, const torch::Tensor& loss1,
                              torch::optim::Optimizer& opt1, PairExecutor& exec);

 private:
  // with skipping on: false (and every gradient cleared) when a gradient is not finite
  bool gradients_finite(std::initializer_list<torch::optim::Optimizer*> opts);
  // with a loss scaler, after the scaled backward: unscales, then steps or (an overflow) skips
  void step_scaled(std::initializer_list<torch::optim::Optimizer*> opts);
  bool skip_non_finite_ = false;
  std::shared_ptr<Parallel> parallel_ = std::make_shared<SingleProcess>();
  std::shared_ptr<LossScaler> scaler_;
};

// The networks' parameters and/or buffers, in a fixed order (the same on every process).
std::vector<torch::Tensor> net_tensors(Method& m, bool params, bool buffers);

// Per-sample cross-entropy (no reduction).
torch::Tensor per_sample_ce(const torch::Tensor& logits, const torch::Tensor& y);

// torch::optim factories shared by the methods.
std::unique_ptr<torch::optim::Optimizer> make_optimizer(const std::vector<torch::Tensor>& params, const struct OptimConfig& o);
void set_optimizer_lr(torch::optim::Optimizer& opt, double lr, double beta1);

}  // namespace ne::train
