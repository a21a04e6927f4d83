#pragma once
// coteach: two networks exchange their small-loss samples (Han et al. 2018; the official
// bhanML/Co-teaching and NoiseEraSAR `final/cross/COTEACHING.py`, algorithms.md §6.1-6.2).
// Per batch each network keeps its int((1 - R(T)) * B) smallest-loss samples and each is updated
// on its PEER's pick (plain mean CE); R(T) ramps from 0 to tau^c over num_gradual epochs, after
// an optional warm-up of warmup_epochs on every sample.
#include <torch/torch.h>

#include <filesystem>

#include <memory>

#include "train/engine/pair_exec.h"
#include "train/methods/classifier.h"

namespace ne::train {

// Small-loss selection of one mini-batch: indices of the floor((1 - forget) * B) smallest losses
// (int() as in the reference, at least 1), ascending by loss.
torch::Tensor small_loss_indices(const torch::Tensor& losses, double forget_rate);

// One co-teaching exchange: each network keeps its small-loss samples, and each network's loss is
// the plain mean CE over the samples its PEER kept.
struct CoTeachLosses {
  torch::Tensor loss1, loss2, keep1, keep2;
};
// groups > 1: the rule within each of `groups` interleaved groups (rows g, g + groups, ...), each
// network's loss the mean over groups of its group losses (method.small_loss_groups).
// rank1 / rank2 (when defined): what each network ranks its samples by (default: its CE).
CoTeachLosses coteach_losses(const torch::Tensor& ce1, const torch::Tensor& ce2, double forget_rate, int groups = 1,
                             const torch::Tensor& rank1 = {}, const torch::Tensor& rank2 = {});

// The debiased small-loss rank (method.small_loss_debias): ce + log p_bar(y), p_bar the mean
// softmax of `logits` over each of `groups` interleaved groups (what one process of a
// groups-process run sees), detached.
torch::Tensor debiased_rank(const torch::Tensor& logits, const torch::Tensor& y, const torch::Tensor& ce, int groups = 1);

// The kNN term of the rank (method.small_loss_knn): per training-split row -log((a k + 1) / (k + C))
// from the agreement file (DataError naming it when its length is not `rows` or a value is
// outside [0, 1]).
torch::Tensor knn_label_nll(const std::filesystem::path& agreement_file, std::int64_t rows, int k, int num_classes);

class CoTeachMethod : public ClassifierMethod {
 public:
  // train_rows: the training split's size (the kNN agreement file must cover it)
  CoTeachMethod(const models::ModelSpec& spec, const TrainConfig& cfg, torch::Device d, std::int64_t train_rows = 0);
  std::string name() const override { return "coteach"; }
  // the plan's forget rate R(T) (and tau, reported) for the epoch's steps
  void begin_epoch(const EpochPlan& plan) override;
  StepStats train_step(const data::Batch& b, int epoch) override;
  void reset_epoch_stats() override;
  void reduce_epoch_stats(Parallel& p) override;
  void save(torch::serialize::OutputArchive& ar) override;
  void load(torch::serialize::InputArchive& ar) override;
  // the plan's forget_rate and tau, and per network the kept fraction and the kept samples' precision against
  // the true labels (a diagnostic: the selection itself never sees them)
  nlohmann::json epoch_info(int epoch) const override;
  bool uses_noise_rate() const override { return true; }
  // method.forget_rate "auto": the noise-rate observer, which estimates tau after the warm-up
  std::vector<std::shared_ptr<TrainObserver>> observers() const override;
  // the two networks' forwards, then backwards, side by side on two threads (same numbers)
  bool set_parallel_nets(bool on) override;

 private:
  EpochPlan plan_;  // this epoch's
  bool estimate_tau_;
  int groups_;
  bool debias_;
  torch::Tensor knn_nll_;  // (train rows,) the kNN term, undefined without method.small_loss_knn
  double knn_weight_ = 0;
  std::unique_ptr<PairExecutor> pair_ = std::make_unique<PairExecutor>(false);
  // this epoch: samples seen, and per network samples kept and how many of them are clean
  torch::Tensor stats_ = torch::zeros({5}, torch::kLong);  // seen, kept1, kept2, clean1, clean2
};

}  // namespace ne::train
