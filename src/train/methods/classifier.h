#pragma once
// The base of the methods that train one or more plain classifiers on one modality (ce, coteach,
// sop): the networks, one optimiser each, checkpoint export and restore.
#include <torch/torch.h>

#include "models/factory.h"
#include "train/config.h"
#include "train/engine/method.h"

namespace ne::train {

class ClassifierMethod : public Method {
 public:
  ClassifierMethod(const models::ModelSpec& spec, const TrainConfig& cfg, int nets, torch::Device device);
  int num_nets() const override { return static_cast<int>(nets_.size()); }
  torch::nn::Module& net_module(int k) override { return *nets_.at(k); }
  torch::Tensor predict(const data::Batch& b, int k) override;
  void begin_epoch(const EpochPlan& plan) override;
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

}  // namespace ne::train
