#pragma once
// Methods that train one or more plain classifiers on one modality: ce (one network, plain
// cross-entropy) and coteach (two networks exchanging their small-loss samples).
#include <torch/torch.h>

#include "models/factory.h"
#include "train/config.h"
#include "train/method.h"

namespace ne::train {

class ClassifierMethod : public Method {
 public:
  ClassifierMethod(const models::ModelSpec& spec, const TrainConfig& cfg, int nets, torch::Device device);
  int num_nets() const override { return static_cast<int>(nets_.size()); }
  torch::nn::Module& net_module(int k) override { return *nets_.at(k); }
  models::Classifier net(int k) const { return nets_.at(k); }
  torch::Tensor predict(const data::Batch& b, int k) override;
  void begin_epoch(int epoch, double lr, double beta1) override;
  void set_lr(double lr) override;
  void set_train(bool train) override;
  void save(torch::serialize::OutputArchive& ar) override;
  void load(torch::serialize::InputArchive& ar) override;
  void export_net(int k, const std::filesystem::path& path) override;
  void restore_net(int k, const std::filesystem::path& path) override;

 protected:
  models::ModelSpec spec_;
  torch::Device device_;
  std::vector<models::Classifier> nets_;
  std::vector<std::unique_ptr<torch::optim::Optimizer>> opts_;
  double beta1_ = 0.9;
};

class CeMethod : public ClassifierMethod {
 public:
  CeMethod(const models::ModelSpec& spec, const TrainConfig& cfg, torch::Device d) : ClassifierMethod(spec, cfg, 1, d) {}
  std::string name() const override { return "ce"; }
  StepStats train_step(const data::Batch& b, int epoch) override;
};

// Small-loss selection of one mini-batch: indices of the floor((1 - forget) * B) smallest losses
// (int() as in the reference), ascending by loss.
torch::Tensor small_loss_indices(const torch::Tensor& losses, double forget_rate);

// One co-teaching exchange: each network keeps its small-loss samples, and each network's loss is
// the plain mean CE over the samples its PEER kept.
struct CoTeachLosses {
  torch::Tensor loss1, loss2, keep1, keep2;
};
CoTeachLosses coteach_losses(const torch::Tensor& ce1, const torch::Tensor& ce2, double forget_rate);

class CoTeachMethod : public ClassifierMethod {
 public:
  CoTeachMethod(const models::ModelSpec& spec, const TrainConfig& cfg, double tau, torch::Device d);
  std::string name() const override { return "coteach"; }
  StepStats train_step(const data::Batch& b, int epoch) override;
  nlohmann::json epoch_info(int epoch) const override;
  double tau() const { return tau_; }

 private:
  double tau_;
  int num_gradual_;
  double exponent_;
  int warmup_;
};

}  // namespace ne::train
