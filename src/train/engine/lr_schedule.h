#pragma once
// Learning-rate (and Adam beta1) plans, evaluated per epoch (and per iteration for cosine).
#include "train/config.h"

namespace ne::train {

struct LrPoint {
  double lr;
  double beta1;  // Adam's beta1 for this epoch (co-teaching plan); otherwise the configured one
};

// epoch is 0-based; iter_frac in [0, 1) is the position inside the epoch (cosine only).
LrPoint lr_at(const OptimConfig& o, const ScheduleConfig& s, int epochs, int epoch, double iter_frac = 0.0);

// Whether the plan changes inside an epoch (the Trainer then sets the lr every step).
bool per_iteration(const ScheduleConfig& s);

// Co-teaching forget rate for an epoch: 0 during the first `warmup` epochs (both networks learn
// from every sample), then linspace(0, tau^c, T_k) over the next T_k epochs, then tau.
double forget_rate_at(double tau, int num_gradual, double exponent, int epoch, int warmup = 0);

}  // namespace ne::train
