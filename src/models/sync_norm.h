#pragma once
// BatchNorm layers that can take their statistics over the global batch of a multi-process job
// (PyTorch's SyncBatchNorm). The models use these instead of torch::nn::BatchNorm{1,2}d; the
// parameters, buffers and state-dict names are the same. Without a reducer (the default, and
// always in eval mode) they are torch's BatchNorm. With one (set_norm_reducer: an in-place sum
// over processes, dist/world.h), a training-mode forward reduces the per-channel sums twice (the
// mean, then the squared deviations from it: the same two-pass statistics as one process) and the
// backward reduces sum(dy) and sum(dy * x_hat), so N processes with batch B normalise exactly as
// one process with batch N * B. Every process must run the same training-mode forwards in the
// same order.
#include <torch/torch.h>

#include <functional>

namespace ne::models {

using NormReducer = std::function<void(torch::Tensor&)>;  // in place: the sum over processes
void set_norm_reducer(NormReducer r);                      // empty: per-process statistics
bool norm_reducer_set();

// x (N, C, ...): the synchronised batch-norm of a training-mode forward.
torch::Tensor sync_batch_norm(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                              torch::Tensor& running_mean, torch::Tensor& running_var, double momentum, double eps);

// torch's BatchNorm{1,2}d, re-implemented (LibTorch's BatchNormImplBase cannot be derived from
// outside the library: its pretty_print is not exported) with the same options, parameters,
// buffers, state-dict names and numerics (torch::batch_norm), plus the synchronised path.
template <int D>
class BatchNormNdImpl : public torch::nn::Cloneable<BatchNormNdImpl<D>> {
 public:
  explicit BatchNormNdImpl(std::int64_t features) : BatchNormNdImpl(torch::nn::BatchNormOptions(features)) {}
  explicit BatchNormNdImpl(const torch::nn::BatchNormOptions& o) : options(o) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  void pretty_print(std::ostream& s) const override {
    s << "ne::models::BatchNorm" << D << "d(" << options.num_features() << ", eps=" << options.eps() << ")";
  }
  torch::nn::BatchNormOptions options;
  torch::Tensor weight, bias, running_mean, running_var, num_batches_tracked;
};
using BatchNorm1dImpl = BatchNormNdImpl<1>;
using BatchNorm2dImpl = BatchNormNdImpl<2>;
TORCH_MODULE_IMPL(BatchNorm1d, BatchNorm1dImpl);
TORCH_MODULE_IMPL(BatchNorm2d, BatchNorm2dImpl);

extern template class BatchNormNdImpl<1>;
extern template class BatchNormNdImpl<2>;

}  // namespace ne::models
