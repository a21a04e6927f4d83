#pragma once
// method.forget_rate "auto": at the start of the first epoch after the warm-up, the method's
// networks score every training sample (un-augmented, eval mode); the confident-learning
// estimate of their mean probabilities against the given labels (select/noise_rate.h; the loss
// mixture is reported beside it) becomes the noise rate of the epoch plans (engine/epoch_plan.h: co-teaching's tau, reported in every later metrics line). It is kept in the resume
// state, printed with its interval and written to result.json as "noise_rate_estimate". The true labels are
// never read.
#include "train/engine/observer.h"
#include "train/select/noise_rate.h"

namespace ne::train {

// The method's networks on `positions` of the training split (un-augmented, eval mode): mean
// class probabilities (N x K row-major) and the mean per-sample CE of the given labels.
struct TrainingPredictions {
  std::vector<float> probs;
  std::vector<double> losses;
  std::vector<std::int64_t> given;
};
TrainingPredictions training_predictions(const TrainContext& ctx, const std::vector<std::int64_t>& positions);

class NoiseRateObserver : public TrainObserver {
 public:
  std::string name() const override { return "noise_rate"; }
  void on_start(const TrainContext& ctx, int first_epoch) override;
  void on_epoch_start(const TrainContext& ctx, int epoch) override;
  void on_finish(const TrainContext& ctx, nlohmann::json& result) override;
  nlohmann::json save() const override { return estimate_; }
  void load(const nlohmann::json& j) override { estimate_ = j; }

 private:
  nlohmann::json estimate_;  // null until made
};

}  // namespace ne::train
