#include "train/engine/coteach_plan.h"

#include <algorithm>
#include <cmath>

namespace ne::train {

CoteachLr coteach_lr_plan(const OptimConfig& o, const ScheduleConfig& s, int epochs, int epoch) {
  CoteachLr p{o.lr, o.beta1};
  const int start = static_cast<int>(s.decay_start * epochs);
  if (epoch >= start) {
    p.lr = o.lr * static_cast<double>(epochs - epoch) / std::max(1, epochs - start);
    p.beta1 = 0.1;
  }
  return p;
}

double forget_rate_at(double tau, int num_gradual, double exponent, int epoch, int warmup) {
  if (epoch < warmup) return 0.0;
  epoch -= warmup;
  const double end = std::pow(tau, exponent);
  if (epoch >= num_gradual) return tau;
  if (num_gradual == 1) return end;
  return end * epoch / (num_gradual - 1);
}

}  // namespace ne::train
