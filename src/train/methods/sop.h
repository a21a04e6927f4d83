#pragma once
// SOP — Sparse Over-Parameterization (Liu et al., ICML 2022; shengliu66/SOP `model/loss.py`),
// as a strategy of the one training loop. One network plus per-sample parameters
// u (N x 1) and v (N x K), indexed by the sample's position in the training split
// (Batch::index), each with its own plain SGD (no momentum, no weight decay, constant lr).
// Spec: shared/docs/algorithms.md §4.
#include <torch/torch.h>

#include "train/methods/classifier.h"

namespace ne::train {

struct SopOptions {
  std::int64_t num_samples = 0;  // N: the training split's size
  double lr_u = 1.0, lr_v = 10.0;
  double balance = 0.0;          // lambda_B (class-balance prior term)
  double consistency = 0.0;      // lambda_C: KL between the weak and the strong view (Batch::x2)
  double init_std = 1e-8;
  // method.warmup_epochs: for the first W epochs u and v stay at their initial ~0 (the network
  // trains on what is then plain cross-entropy), so that u cannot explain away every sample of a
  // class the network has not learned yet (docs/baselines.md); 0 = from the first step (reference)
  int warmup_epochs = 0;
};

// The SOP loss terms for one batch. u_b: (B, 1), v_b: (B, K) (the rows of u, v for the batch),
// logits: (B, K), y: (B,) long noisy labels. Gradient routing as in the reference:
//   ce:  network and u (V enters under stop-gradient)
//   mse: u and v only (the network's part is the detached one-hot argmax)
struct SopLoss {
  torch::Tensor ce, mse, balance, total;
};
SopLoss sop_loss(const torch::Tensor& logits, const torch::Tensor& y, const torch::Tensor& u_b,
                 const torch::Tensor& v_b, double balance_weight);
// SOP+'s consistency term: mean over the batch of KL(softmax(weak) [stop-grad] || softmax(strong)),
// summed over classes; only the strong view's logits get gradient.
torch::Tensor sop_consistency_loss(const torch::Tensor& weak_logits, const torch::Tensor& strong_logits);

class SopMethod : public ClassifierMethod {
 public:
  SopMethod(const models::ModelSpec& spec, const TrainConfig& cfg, const SopOptions& o, torch::Device d);
  std::string name() const override { return "sop"; }
  // SOP+ (consistency > 0) trains on a second, strongly augmented view of each sample
  void adjust_train_loader(data::LoaderOptions& o) const override { o.second_view = o_.consistency > 0; }
  StepStats train_step(const data::Batch& b, int epoch) override;
  void save(torch::serialize::OutputArchive& ar) override;
  void load(torch::serialize::InputArchive& ar) override;
  nlohmann::json epoch_info(int epoch) const override;
  const torch::Tensor& u() const { return u_; }
  const torch::Tensor& v() const { return v_; }

 private:
  SopOptions o_;
  torch::Tensor u_, v_;
  std::unique_ptr<torch::optim::SGD> opt_u_, opt_v_;
};

}  // namespace ne::train
