#pragma once
// NPC's generative model as a Method of the Trainer (so it gets the same resume, atomic
// checkpoints and outputs as every other method): trained with Adam on the classifier's
// predictions yhat (Batch::y) against the KNN prior; predict() is the calibrated posterior
// log p(y|x) = log sum_j p(y | yhat=j, x) p(yhat=j | x).
#include <torch/torch.h>

#include "models/classifier.h"
#include "train/baselines/npc/npc_model.h"
#include "train/config.h"
#include "train/engine/method.h"

namespace ne::train {

class NpcMethod : public Method {
 public:
  // alpha_prior: (N, K) Dirichlet prior per training position; classifier: frozen, eval mode.
  NpcMethod(NpcModel model, models::Classifier classifier, torch::Tensor alpha_prior, double beta, const OptimConfig& o,
            torch::Device d);
  std::string name() const override { return "npc"; }
  int num_nets() const override { return 1; }
  torch::nn::Module& net_module(int) override { return *model_; }
  torch::Tensor predict(const data::Batch& b, int k) override;
  void adjust_train_loader(data::LoaderOptions& o) const override { o.drop_last = false; }
  void begin_epoch(const EpochPlan& plan) override;
  void reset_epoch_stats() override;
  void set_lr(double lr) override;
  StepStats train_step(const data::Batch& b, int epoch) override;
  void set_train(bool train) override;
  void save(torch::serialize::OutputArchive& ar) override;
  void load(torch::serialize::InputArchive& ar) override;
  nlohmann::json epoch_info(int epoch) const override;  // recon and kl per sample
  void export_net(int k, const std::filesystem::path& path) override;
  void restore_net(int k, const std::filesystem::path& path) override;

 private:
  NpcModel model_;
  models::Classifier classifier_;
  torch::Tensor alpha_prior_;
  double beta_;
  torch::Device device_;
  std::unique_ptr<torch::optim::Optimizer> opt_;
  torch::Tensor sums_ = torch::zeros({3}, torch::kDouble);  // samples, recon, kl
};

}  // namespace ne::train
