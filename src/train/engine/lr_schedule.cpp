#include "train/engine/lr_schedule.h"

#include <cmath>

namespace ne::train {

LrPoint lr_at(const OptimConfig& o, const ScheduleConfig& s, int epochs, int epoch, double iter_frac) {
  LrPoint p{o.lr, o.beta1};
  if (s.kind == ScheduleKind::constant) return p;
  if (s.kind == ScheduleKind::step) {
    if (epoch < s.warmup_epochs) {
      p.lr = o.lr * (epoch + 1) / s.warmup_epochs;
    } else {
      int n = 0;
      for (int st : s.steps) n += epoch >= st;
      p.lr = o.lr * std::pow(s.gamma, n);
    }
    return p;
  }
  if (s.kind == ScheduleKind::cosine) {
    if (epoch < s.warmup_epochs) {
      p.lr = o.lr * (epoch + 1) / s.warmup_epochs;
    } else {
      const double total = std::max(1, epochs - s.warmup_epochs);
      const double t = (epoch - s.warmup_epochs + iter_frac) / total;
      const double lo = o.lr * s.min_factor;
      p.lr = lo + 0.5 * (o.lr - lo) * (1 + std::cos(M_PI * t));
    }
    return p;
  }
  // coteach: Co-teaching's plan (alpha_plan / beta1_plan)
  const int start = static_cast<int>(s.decay_start * epochs);
  if (epoch >= start) {
    p.lr = o.lr * static_cast<double>(epochs - epoch) / std::max(1, epochs - start);
    p.beta1 = 0.1;
  }
  return p;
}

bool per_iteration(const ScheduleConfig& s) { return s.kind == ScheduleKind::cosine; }

double forget_rate_at(double tau, int num_gradual, double exponent, int epoch, int warmup) {
  if (epoch < warmup) return 0.0;
  epoch -= warmup;
  const double end = std::pow(tau, exponent);
  if (epoch >= num_gradual) return tau;
  if (num_gradual == 1) return end;
  return end * epoch / (num_gradual - 1);
}

}  // namespace ne::train
