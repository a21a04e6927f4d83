#pragma once
// The generic learning-rate schedules (step, cosine, constant), evaluated per epoch (and per
// iteration for cosine). Co-teaching's own plan (schedule.kind "coteach": its alpha / beta1 plan)
// is in coteach_plan.h; engine/epoch_plan.h puts them together into one plan per epoch.
#include "train/config.h"

namespace ne::train {

// epoch is 0-based; iter_frac in [0, 1) is the position inside the epoch (cosine only).
// s.kind must not be coteach (ne::Error: that plan is coteach_lr_plan's).
double lr_at(const OptimConfig& o, const ScheduleConfig& s, int epochs, int epoch, double iter_frac = 0.0);

// Whether the plan changes inside an epoch (the Trainer then sets the lr every step).
bool per_iteration(const ScheduleConfig& s);

}  // namespace ne::train
