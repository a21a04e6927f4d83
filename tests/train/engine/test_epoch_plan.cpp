// The per-epoch plan (engine/epoch_plan.h) a method receives in begin_epoch: for co-teaching the
// values the schedule and the method computed themselves before the plan existed.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "train/config.h"
#include "train/engine/epoch_plan.h"

using namespace ne;
using namespace ne::train;

namespace {
// The co-teaching schedule as lr_at's "coteach" branch and CoTeachMethod::forget_rate computed it
// before the plan (restated from the old code, not from coteach_plan.cpp).
struct OldPlan {
  double lr, beta1, forget;
};
OldPlan old_coteach(const TrainConfig& c, double tau, int epoch) {
  OldPlan p{c.optim.lr, c.optim.beta1, 0.0};
  const int start = static_cast<int>(c.schedule.decay_start * c.epochs);
  if (epoch >= start) {
    p.lr = c.optim.lr * static_cast<double>(c.epochs - epoch) / std::max(1, c.epochs - start);
    p.beta1 = 0.1;
  }
  int e = epoch;
  if (e < c.method.warmup_epochs) return p;
  e -= c.method.warmup_epochs;
  const double end = std::pow(tau, c.method.exponent);
  p.forget = e >= c.method.num_gradual ? tau : c.method.num_gradual == 1 ? end : end * e / (c.method.num_gradual - 1);
  return p;
}

TrainConfig coteach_config() {  // configs/ntu60-xsub-coteach-adam.json's plan
  TrainConfig c;
  c.method.name = MethodKind::coteach;
  c.optim.name = OptimizerKind::adam;
  c.optim.lr = 1e-3;
  c.schedule.kind = ScheduleKind::coteach;
  c.schedule.decay_start = 0.6;
  c.epochs = 55;
  c.method.num_gradual = 10;
  return c;
}
}  // namespace

TEST_CASE("epoch plan: co-teaching's lr, beta1 and forget rate equal the old schedule's at every epoch", "[unit][schedule]") {
  auto c = coteach_config();
  c.method.warmup_epochs = GENERATE(0, 3);
  c.method.exponent = GENERATE(1.0, 2.0);
  const double tau = 0.4;
  const EpochPlanner planner(c, 1.0, tau);
  for (int e = 0; e < c.epochs; ++e) {
    INFO("epoch " << e << " warm-up " << c.method.warmup_epochs << " exponent " << c.method.exponent);
    const auto p = planner.at(e);
    const auto want = old_coteach(c, tau, e);
    CHECK(p.epoch == e);
    CHECK(p.lr == want.lr);  // bit-equal: the same arithmetic
    CHECK(p.beta1 == want.beta1);
    CHECK(p.forget_rate == want.forget);
    CHECK(p.noise_rate == tau);
  }
  // spot values: decay from int(0.6 * 55) = 33, ramp over 10 epochs
  c.method.warmup_epochs = 0;
  c.method.exponent = 1.0;
  const EpochPlanner p2(c, 1.0, tau);
  CHECK(p2.at(32).lr == Approx(1e-3));
  CHECK(p2.at(33).beta1 == Approx(0.1));
  CHECK(p2.at(54).lr == Approx(1e-3 / 22.0));
  CHECK(p2.at(0).forget_rate == 0.0);
  CHECK(p2.at(9).forget_rate == Approx(0.4));
}

TEST_CASE("epoch plan: --scale-lr multiplies the rate, an estimate replaces tau from then on", "[unit][schedule]") {
  auto c = coteach_config();
  c.schedule.kind = ScheduleKind::step;
  c.schedule.warmup_epochs = 0;
  c.schedule.steps = {2};
  c.optim.lr = 0.1;
  c.optim.beta1 = 0.8;
  EpochPlanner planner(c, 2.0, 0.0);
  CHECK(planner.at(0).lr == 0.1 * 2.0);
  CHECK(planner.at(2).lr == Approx(0.02));
  CHECK(planner.at(3).beta1 == 0.8);  // a generic schedule keeps the configured beta1
  CHECK_FALSE(planner.per_iteration());
  CHECK(planner.at(20).forget_rate == 0.0);  // tau 0 ("auto" before its estimate)
  planner.set_noise_rate(0.3);
  CHECK(planner.noise_rate() == 0.3);
  CHECK(planner.at(20).forget_rate == 0.3);
  CHECK(planner.at(20).noise_rate == 0.3);
  c.schedule.kind = ScheduleKind::cosine;
  const EpochPlanner cosine(c, 1.0, 0.0);
  CHECK(cosine.per_iteration());
  CHECK(cosine.lr_within(0, 0.0) == Approx(0.1));
  CHECK(cosine.lr_within(0, 0.5) < cosine.lr_within(0, 0.0));
}
