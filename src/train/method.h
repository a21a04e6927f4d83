#pragma once
// A training method plugs into the one training loop (loop.h). It owns its networks and
// optimizers; the loop owns data, schedule, evaluation, checkpoints and metrics.
#include <torch/torch.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/loader.h"
#include "models/classifier.h"

namespace ne::train {

// What one optimisation step reports (summed over the batch; the loop averages).
struct StepStats {
  double loss = 0.0;
  std::int64_t samples = 0;
  std::int64_t correct = 0;           // argmax == training (noisy) label, first network
  // per network: samples kept by the small-loss criterion, and how many of them are truly clean
  std::vector<std::int64_t> kept, kept_clean;
};

class Method {
 public:
  virtual ~Method() = default;
  virtual std::string name() const = 0;
  // Networks that the loop evaluates (co-teaching: 2) and checkpoints.
  virtual int num_nets() const = 0;
  virtual torch::nn::Module& net_module(int k) = 0;
  // Logits of network k for an (unaugmented) batch, in eval mode; used by evaluation.
  virtual torch::Tensor predict(const data::Batch& b, int k) = 0;
  // Called once per epoch before the first step (learning rate, Adam beta1, epoch-level state).
  virtual void begin_epoch(int epoch, double lr, double beta1) = 0;
  // For per-iteration schedules.
  virtual void set_lr(double lr) = 0;
  virtual StepStats train_step(const data::Batch& b, int epoch) = 0;
  virtual void set_train(bool train) = 0;
  // Optimizer states and any per-sample state, for exact resume.
  virtual void save(torch::serialize::OutputArchive& ar) = 0;
  virtual void load(torch::serialize::InputArchive& ar) = 0;
  // Extra per-epoch metrics (e.g. co-teaching's forget rate).
  virtual nlohmann::json epoch_info(int epoch) const { return nlohmann::json::object(); }
  // Writes network k as a deployable checkpoint / restores it in place from one.
  virtual void export_net(int k, const std::filesystem::path& path) = 0;
  virtual void restore_net(int k, const std::filesystem::path& path) = 0;
};

// Per-sample cross-entropy (no reduction).
torch::Tensor per_sample_ce(const torch::Tensor& logits, const torch::Tensor& y);

// torch::optim factories shared by the methods.
std::unique_ptr<torch::optim::Optimizer> make_optimizer(const std::vector<torch::Tensor>& params, const struct OptimConfig& o);
void set_optimizer_lr(torch::optim::Optimizer& opt, double lr, double beta1);

}  // namespace ne::train
