#include "train/engine/lr_schedule.h"

#include <cmath>

#include "common/error.h"

namespace ne::train {

double lr_at(const OptimConfig& o, const ScheduleConfig& s, int epochs, int epoch, double iter_frac) {
  NE_CHECK(s.kind != ScheduleKind::coteach, Error, "schedule.kind coteach is co-teaching's plan (coteach_lr_plan)");
  if (s.kind == ScheduleKind::constant) return o.lr;
  if (epoch < s.warmup_epochs) return o.lr * (epoch + 1) / s.warmup_epochs;
  if (s.kind == ScheduleKind::step) {
    int n = 0;
    for (int st : s.steps) n += epoch >= st;
    return o.lr * std::pow(s.gamma, n);
  }
  // cosine
  const double total = std::max(1, epochs - s.warmup_epochs);
  const double t = (epoch - s.warmup_epochs + iter_frac) / total;
  const double lo = o.lr * s.min_factor;
  return lo + 0.5 * (o.lr - lo) * (1 + std::cos(M_PI * t));
}

bool per_iteration(const ScheduleConfig& s) { return s.kind == ScheduleKind::cosine; }

}  // namespace ne::train
