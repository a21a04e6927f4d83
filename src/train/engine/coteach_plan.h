#pragma once
// Co-teaching's per-epoch plans (Han et al. 2018; the official bhanML/Co-teaching code):
// alpha_plan / beta1_plan, the learning rate and Adam's beta1 of schedule.kind "coteach", and the
// forget rate R(T). engine/epoch_plan.h hands them to the method once per epoch.
#include "train/config.h"

namespace ne::train {

struct CoteachLr {
  double lr;
  double beta1;
};

// The configured rate and beta1 until decay_start * epochs, then a linear decay of the rate to
// lr / (epochs - start) at the last epoch with beta1 0.1.
CoteachLr coteach_lr_plan(const OptimConfig& o, const ScheduleConfig& s, int epochs, int epoch);

// Co-teaching forget rate for an epoch: 0 during the first `warmup` epochs (both networks learn
// from every sample), then linspace(0, tau^c, T_k) over the next T_k epochs, then tau.
double forget_rate_at(double tau, int num_gradual, double exponent, int epoch, int warmup = 0);

}  // namespace ne::train
