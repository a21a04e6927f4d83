#pragma once
// moco: label-free contrastive pretraining as a method of the Trainer (pretrain/moco.h for the
// network, pretrain/views.h for the two views). It never reads a label: train_step uses only the
// batch's sequences (b.x), never b.y / b.y_true, and the training set it sees (the config must
// have val_fraction 0) and its order do not depend on the labels either; so changing every
// training label leaves the weights bit-identical. Each step:
//   two views of every sequence, each sample and view from its own seeded generator (a function
//   of seed, epoch, batch and row: resume is exact); q = query(view 1), k = key(view 2); InfoNCE
//   against the queue (or the batch's other keys with queue 0); one optimiser step on the query
//   side; then the key side's momentum update and the keys enqueued (after the step, so a skipped
//   step leaves both untouched; the same sequence of key encoders as MoCo's update-before-keys).
// Per epoch (pretrain.knn_every) the readout: kNN top-1 of the backbone's pooled embedding on the
// test split against the training split's given labels (and true labels with a noisy label file).
// Outputs: encoder.pt (models/encoder_io.h) via export_net; predict() gives the embedding.
// Not in multi-process jobs (the queue would need the keys of every process).
#include <torch/torch.h>

#include "models/factory.h"
#include "train/config.h"
#include "train/engine/method.h"
#include "train/pretrain/moco.h"

namespace ne::train {

class MocoMethod : public Method {
 public:
  MocoMethod(const models::ModelSpec& spec, const TrainConfig& cfg, torch::Device d);
  std::string name() const override { return "moco"; }
  int num_nets() const override { return 1; }
  torch::nn::Module& net_module(int) override { return *net_; }
  torch::Tensor predict(const data::Batch& b, int k) override;  // the embedding (N, F)
  void adjust_train_loader(data::LoaderOptions& o) const override;
  void begin_epoch(const EpochPlan& plan) override;
  void set_parallel(std::shared_ptr<Parallel> p) override;  // refuses a multi-process job
  void set_lr(double lr) override;
  StepStats train_step(const data::Batch& b, int epoch) override;
  void set_train(bool train) override { net_->train(train); }
  void save(torch::serialize::OutputArchive& ar) override;
  void load(torch::serialize::InputArchive& ar) override;
  void export_net(int k, const std::filesystem::path& path) override;
  void restore_net(int k, const std::filesystem::path& path) override;
  bool label_free() const override { return true; }
  nlohmann::json readout(const TrainContext& ctx, int epoch) override;
  MocoNet& net() { return net_; }

 private:
  std::vector<Rng> view_rngs(const data::Batch& b, int epoch, int view) const;
  models::ModelSpec spec_;
  TrainConfig cfg_;
  PretrainConfig p_;
  torch::Device device_;
  MocoNet net_{nullptr};
  std::unique_ptr<torch::optim::Optimizer> opt_;
  double beta1_ = 0.9;
};

}  // namespace ne::train
