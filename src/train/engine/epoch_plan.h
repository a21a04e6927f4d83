#pragma once
// The plan of one epoch as a method receives it (Method::begin_epoch): the learning rate, Adam's
// beta1 and co-teaching's forget rate. The EpochPlanner makes it from the config: the generic
// schedule (lr_schedule.h) or co-teaching's alpha / beta1 plan for schedule.kind "coteach", and
// co-teaching's forget-rate plan (coteach_plan.h) from the noise rate tau, which
// method.forget_rate "auto" replaces with its estimate after the warm-up (noise_rate_observer.h).
#include "data/dataset.h"
#include "train/config.h"

namespace ne::train {

struct EpochPlan {
  int epoch = 0;
  double lr = 0;           // the epoch's learning rate (times --scale-lr)
  double beta1 = 0.9;      // Adam's beta1 for the epoch
  double noise_rate = 0;   // co-teaching's tau (told, the label file's, or the estimate once made)
  double forget_rate = 0;  // co-teaching's R(T): the share of each batch a network drops
};

class EpochPlanner {
 public:
  // lr_scale: --scale-lr's factor (1 without it); noise_rate: tau before any estimate
  EpochPlanner(const TrainConfig& cfg, double lr_scale, double noise_rate);
  EpochPlan at(int epoch) const;
  // Whether the rate changes inside an epoch (cosine), and the rate at iter_frac in [0, 1) of it.
  bool per_iteration() const;
  double lr_within(int epoch, double iter_frac) const;
  void set_noise_rate(double tau) { tau_ = tau; }
  double noise_rate() const { return tau_; }

 private:
  OptimConfig optim_;
  ScheduleConfig schedule_;
  MethodConfig method_;
  int epochs_;
  double scale_, tau_;
};

// tau before the run: method.forget_rate's value, the label file's noise ratio, or 0 for "auto"
// (estimated later); logged.
double initial_noise_rate(const TrainConfig& cfg, const data::Dataset& ds);

}  // namespace ne::train
