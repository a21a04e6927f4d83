#include <torch/torch.h>

#include "train/engine/parallel.h"

#include <vector>

#include "common/error.h"
#include "common/rng.h"
#include "dist/world.h"
#include "train/engine/train_state.h"
#include "train/engine/method.h"

namespace ne::train {
namespace {

class C10dGroup final : public Parallel {
 public:
  int rank() const override { return dist::rank(); }
  int world_size() const override { return dist::world_size(); }
  double lr_scale() const override { return dist::lr_scale(); }
  bool sync_bn() const override { return dist::sync_bn(); }
  std::string describe() const override { return dist::describe(); }
  void share_networks(Method& m) override { dist::broadcast(net_tensors(m, true, true)); }
  bool any(bool flag) override { return dist::any(flag); }
  void barrier() override { dist::barrier(); }

  void reduce(EpochSums& sm, Method& m) override {
    auto t = torch::tensor({sm.loss, double(sm.samples), double(sm.correct), double(sm.steps), double(sm.skipped)},
                           torch::kDouble);
    dist::allreduce_sum(t);
    sm.loss = t[0].item<double>();
    sm.samples = static_cast<std::int64_t>(t[1].item<double>());
    sm.correct = static_cast<std::int64_t>(t[2].item<double>());
    sm.steps = static_cast<std::int64_t>(t[3].item<double>());
    sm.skipped = static_cast<std::int64_t>(t[4].item<double>());
    m.reduce_epoch_stats(*this);
  }

  void keep_on_writer(EpochSums& sm, Method& m) override {
    if (rank() == 0) return;
    const double secs = sm.seconds;
    sm = EpochSums{};
    sm.seconds = secs;
    m.reset_epoch_stats();
  }

  void end_epoch(EpochSums& sm, Method& m) override {
    reduce(sm, m);  // the metrics describe the global batch
    sm.steps /= world_size();
    sm.skipped /= world_size();
    if (!sync_bn()) dist::broadcast(net_tensors(m, false, true));
  }

  std::uint64_t step_seed(std::uint64_t seed) const override {
    return rank() == 0 ? seed : derive_seed(seed, static_cast<std::uint64_t>(rank()));
  }
  void backward_and_average(const at::Tensor& loss, const std::vector<at::Tensor>& params) override {
    dist::backward_and_average(loss, params);
  }
  void allreduce_sum(at::Tensor& t) override { dist::allreduce_sum(t); }
  std::vector<at::Tensor> all_gather_rows(const at::Tensor& mine) override { return dist::all_gather_rows(mine); }
};

}  // namespace

void SingleProcess::backward_and_average(const at::Tensor& loss, const std::vector<at::Tensor>&) { loss.backward(); }

std::shared_ptr<Parallel> c10d_group() {
  NE_CHECK(dist::active(), Error, "no multi-process job to work in (dist::init joined none)");
  return std::make_shared<C10dGroup>();
}

std::shared_ptr<Parallel> process_parallel() {
  if (dist::active()) return c10d_group();
  return std::make_shared<SingleProcess>();
}

}  // namespace ne::train
