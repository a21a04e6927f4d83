#pragma once
// CM-MoE fine-tuning as a method of the training loop: the gate (and optionally the experts)
// trained with cross-entropy on the fused logits, over batches that carry the experts' modalities
// (joint, bone and motion by default) from one augmentation draw, in modality order.
#include <torch/torch.h>

#include <filesystem>
#include <map>

#include "data/per_modality.h"
#include "models/moe.h"
#include "train/config.h"
#include "train/engine/pair_exec.h"
#include "train/engine/method.h"

namespace ne::train {

struct MoeConfig {
  data::PerModality<std::filesystem::path> experts;  // expert checkpoints (noiseerasar classifier .pt)
  bool unfreeze_experts = false;               // the reference code trains the experts too
  bool cache_experts = false;                  // frozen experts: logits computed once, un-augmented
  models::MoeFuse fuse = models::MoeFuse::logits;  // logits (reference code) | probs (paper Eq. 2)
  int gate_base_channels = 64;
  double gate_dropout = 0.1;
  // Small-loss fine-tuning: each batch's loss is the mean over its floor((1 - forget_rate) * B)
  // smallest per-sample losses (co-teaching's rule, one network), so the clean set's remaining wrong
  // labels weigh less; 0 = every sample (the reference). forget_residual (the pipeline's moe stage):
  // forget_rate = the share of wrong labels the noise-rate estimate leaves in the clean set
  // (select/selector.h residual_noise_rate), computed when the stage runs.
  double forget_rate = 0;
  bool forget_residual = false;
  // Forward loss correction (Patrini et al. 2017) for symmetric noise of rate rho left in the clean
  // set: the loss is -log q_y, q_y = rho / (C - 1) + p_y (1 - rho C / (C - 1)), the probability the
  // fused prediction p gives the observed label through the noise. A sample whose label the model
  // contradicts (p_y -> 0) stops pulling (its gradient vanishes); one it agrees with trains as with
  // cross-entropy. Unlike forget_rate it drops no hard sample outright. 0 = plain cross-entropy.
  // correct_residual (the pipeline's moe stage): rho = the residual rate as for forget_residual.
  double noise_correction = 0;
  bool correct_residual = false;
  void validate() const;  // forget_rate in [0, 1), noise_correction in [0, 1)
  // the options a run config sets (the run's "moe" section; the expert paths are wiring)
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("unfreeze_experts", s.unfreeze_experts), v("cache_experts", s.cache_experts), v("fuse", s.fuse),
        v("gate_base_channels", s.gate_base_channels), v("gate_dropout", s.gate_dropout),
        v("forget_rate", s.forget_rate), v("forget_residual", s.forget_residual),
        v("noise_correction", s.noise_correction), v("correct_residual", s.correct_residual);
  }
};

class MoeMethod : public Method {
 public:
  MoeMethod(const MoeConfig& mc, const TrainConfig& cfg, const SkeletonLayout& layout, int persons, torch::Device d);
  std::string name() const override { return "moe"; }
  int num_nets() const override { return 1; }
  torch::nn::Module& net_module(int) override { return *moe_; }
  torch::Tensor predict(const data::Batch& b, int k) override;
  void begin_epoch(const EpochPlan& plan) override;
  void reset_epoch_stats() override;
  void reduce_epoch_stats(Parallel& p) override;
  void set_lr(double lr) override;
  StepStats train_step(const data::Batch& b, int epoch) override;
  void set_train(bool train) override { moe_->train(train); }
  void save(torch::serialize::OutputArchive& ar) override;
  void load(torch::serialize::InputArchive& ar) override;
  nlohmann::json epoch_info(int epoch) const override;
  void export_net(int k, const std::filesystem::path& path) override;
  void restore_net(int k, const std::filesystem::path& path) override;
  // The gate and the first expert on one thread, the other experts on another, forward
  // and (experts trained) backward: the same numbers. Not when an expert draws random numbers
  // (dropout) beside the gate's dropout.
  bool set_parallel_nets(bool on) override;
  // Precomputes expert logits (N x E x K) for the given un-augmented loader (cache_experts).
  void build_cache(data::Loader& loader);

 private:
  models::MoeOutput fused(const data::Batch& b, bool use_cache);
  // every sample's training loss: cross-entropy, or with noise_correction the forward-corrected one
  torch::Tensor per_sample_loss(const torch::Tensor& logits, const torch::Tensor& y) const;
  MoeConfig mc_;
  torch::Device device_;
  std::int64_t num_classes_ = 0;
  models::MoE moe_{nullptr};
  std::unique_ptr<torch::optim::Optimizer> opt_;
  std::vector<data::Modality> modalities_;       // the experts', in the gate's order
  std::map<std::int64_t, torch::Tensor> cache_;  // dataset index -> (E, K) expert logits
  torch::Tensor weight_sum_;                     // (E): this epoch's gate weights, summed
  std::int64_t weight_count_ = 0;
  bool expert_copies_written_ = false;  // this process has copied the input experts beside its checkpoints
  bool experts_use_dropout_ = false;
  std::unique_ptr<PairExecutor> pair_ = std::make_unique<PairExecutor>(false);
};

// A saved MoE (gate + experts): load for evaluation; its names() are the experts' modalities.
models::MoE load_moe(const std::filesystem::path& path, torch::Device device);

}  // namespace ne::train
