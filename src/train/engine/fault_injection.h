#pragma once
// Faults on purpose, for the tests of crash recovery, --nan-policy and multi-process runs: one
// observer that only tests (and the CLI's hidden testing options, cmd_train's --abort-after-steps,
// --test-nan-at-step, --test-rank-weights) install; a Trainer without it injects nothing.
#include <cstdint>
#include <filesystem>
#include <memory>

#include "train/engine/observer.h"

namespace ne::train {

struct FaultPlan {
  std::int64_t abort_after_steps = 0;  // SIGKILL this process after this many steps (0: never)
  std::int64_t nan_at_step = -1;       // one NaN in the input of this step (epoch * batches + batch; -1: none)
  // every process writes its final networks' parameters and buffers to <dir>/rank<R>.pt (a
  // torch::save'd tensor list), rank 0 included (the one test output every process writes)
  std::filesystem::path rank_weights_dir;
  bool any() const { return abort_after_steps > 0 || nan_at_step >= 0 || !rank_weights_dir.empty(); }
};

class FaultInjection : public TrainObserver {
 public:
  explicit FaultInjection(FaultPlan plan) : plan_(std::move(plan)) {}
  void before_step(const TrainContext& ctx, int epoch, data::Batch& b) override;
  void on_step(const TrainContext& ctx, const StepReport& s) override;
  void on_finish(const TrainContext& ctx, nlohmann::json& result) override;

 private:
  FaultPlan plan_;
  std::int64_t steps_ = 0;  // steps this process ran (a resumed process counts afresh)
};

// The observer for `plan`, or null when it asks for no fault.
std::shared_ptr<TrainObserver> fault_injection(const FaultPlan& plan);

}  // namespace ne::train
