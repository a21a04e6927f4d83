#include <torch/torch.h>

#include "train/engine/fault_injection.h"

#include <csignal>
#include <limits>
#include <vector>

#include "common/fs.h"

namespace ne::train {

void FaultInjection::before_step(const TrainContext& ctx, int epoch, data::Batch& b) {
  if (plan_.nan_at_step < 0 || epoch * ctx.batches_per_epoch + b.batch_index != plan_.nan_at_step) return;
  b.x.at(0) = b.x.at(0).clone();
  b.x.at(0).view(-1)[0] = std::numeric_limits<float>::quiet_NaN();
}

void FaultInjection::on_step(const TrainContext&, const StepReport&) {
  if (plan_.abort_after_steps > 0 && ++steps_ >= plan_.abort_after_steps) std::raise(SIGKILL);
}

void FaultInjection::on_finish(const TrainContext& ctx, nlohmann::json&) {
  if (plan_.rank_weights_dir.empty()) return;
  std::vector<torch::Tensor> all;
  for (auto& t : net_tensors(ctx.method, true, true)) all.push_back(t.detach().cpu());
  fs::ensure_dir(plan_.rank_weights_dir);
  torch::save(all, (plan_.rank_weights_dir / fmt::format("rank{}.pt", ctx.process.parallel->rank())).string());
}

std::shared_ptr<TrainObserver> fault_injection(const FaultPlan& plan) {
  if (!plan.any()) return nullptr;
  return std::make_shared<FaultInjection>(plan);
}

}  // namespace ne::train
