#include "train/engine/epoch_plan.h"

#include "common/log.h"
#include "train/engine/coteach_plan.h"
#include "train/engine/loaders.h"
#include "train/engine/lr_schedule.h"

namespace ne::train {

EpochPlanner::EpochPlanner(const TrainConfig& cfg, double lr_scale, double noise_rate)
    : optim_(cfg.optim), schedule_(cfg.schedule), method_(cfg.method), epochs_(cfg.epochs), scale_(lr_scale),
      tau_(noise_rate) {}

EpochPlan EpochPlanner::at(int epoch) const {
  EpochPlan p;
  p.epoch = epoch;
  if (schedule_.kind == ScheduleKind::coteach) {
    const auto c = coteach_lr_plan(optim_, schedule_, epochs_, epoch);
    p.lr = c.lr * scale_;
    p.beta1 = c.beta1;
  } else {
    p.lr = lr_at(optim_, schedule_, epochs_, epoch) * scale_;
    p.beta1 = optim_.beta1;
  }
  p.noise_rate = tau_;
  p.forget_rate = forget_rate_at(tau_, method_.num_gradual, method_.exponent, epoch, method_.warmup_epochs);
  return p;
}

bool EpochPlanner::per_iteration() const { return train::per_iteration(schedule_); }

double EpochPlanner::lr_within(int epoch, double iter_frac) const {
  return scale_ * lr_at(optim_, schedule_, epochs_, epoch, iter_frac);
}

double initial_noise_rate(const TrainConfig& cfg, const data::Dataset& ds) {
  const auto& fr = cfg.method.forget_rate;
  if (fr.is_auto()) {
    NE_LOG_INFO("[coteach] forget rate tau: estimated from the training losses after {} warm-up epoch(s)",
                cfg.method.warmup_epochs);
    return 0.0;
  }
  const double tau = fr.is_given() ? fr.value : label_noise_ratio(ds, cfg.labels);
  NE_LOG_INFO("[coteach] forget rate tau = {:.3f}{}", tau, fr.is_given() ? "" : " (the label file's noise ratio)");
  return tau;
}

}  // namespace ne::train
