#include <torch/torch.h>

#include "models/sync_norm.h"

#include "common/error.h"

namespace ne::models {
namespace {

NormReducer& reducer() {
  static NormReducer r;
  return r;
}

std::vector<std::int64_t> reduce_dims(const torch::Tensor& x) {
  std::vector<std::int64_t> d{0};
  for (std::int64_t i = 2; i < x.dim(); ++i) d.push_back(i);
  return d;
}

std::vector<std::int64_t> channel_shape(const torch::Tensor& x) {
  std::vector<std::int64_t> s(x.dim(), 1);
  s[1] = x.size(1);
  return s;
}

struct SyncBatchNormFn : torch::autograd::Function<SyncBatchNormFn> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, torch::Tensor x, torch::Tensor weight,
                               torch::Tensor bias, torch::Tensor running_mean, torch::Tensor running_var,
                               double momentum, double eps) {
    const auto dims = reduce_dims(x);
    const auto cs = channel_shape(x);
    const auto C = x.size(1);
    // pass 1: the global mean (the count rides along in the last slot)
    auto s = torch::cat({x.sum(dims).to(torch::kDouble), torch::tensor({double(x.numel() / C)}, torch::kDouble).to(x.device())});
    reducer()(s);
    const double n = s[C].item<double>();
    NE_CHECK(n > 1, Error, "sync batch-norm: {} values per channel over all processes (need more than one)", n);
    auto mean = (s.narrow(0, 0, C) / n).to(x.scalar_type());
    // pass 2: squared deviations from the global mean
    auto xc = x - mean.view(cs);
    auto q = (xc * xc).sum(dims).to(torch::kDouble);
    reducer()(q);
    auto var = q / n;
    auto invstd = (var + eps).rsqrt().to(x.scalar_type());
    auto xhat = xc * invstd.view(cs);
    {
      torch::NoGradGuard ng;
      running_mean.mul_(1 - momentum).add_(mean.to(running_mean.scalar_type()) * momentum);
      running_var.mul_(1 - momentum).add_((var * (n / (n - 1))).to(running_var.scalar_type()) * momentum);
    }
    ctx->save_for_backward({xhat, invstd, weight});
    ctx->saved_data["n"] = n;
    return xhat * weight.view(cs) + bias.view(cs);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    auto saved = ctx->get_saved_variables();
    auto xhat = saved[0], invstd = saved[1], weight = saved[2];
    const double n = ctx->saved_data["n"].toDouble();
    auto dy = grads[0];
    const auto dims = reduce_dims(dy);
    const auto cs = channel_shape(dy);
    const auto C = dy.size(1);
    auto sdy = dy.sum(dims);
    auto sdyx = (dy * xhat).sum(dims);
    // the local sums are the parameters' gradients (averaged over processes afterwards like every
    // gradient); the global sums give the input's gradient
    auto g = torch::cat({sdy, sdyx}).to(torch::kDouble);
    reducer()(g);
    auto gsdy = g.narrow(0, 0, C).to(dy.scalar_type());
    auto gsdyx = g.narrow(0, C, C).to(dy.scalar_type());
    auto dx = (weight * invstd).view(cs) * (dy - (gsdy / n).view(cs) - xhat * (gsdyx / n).view(cs));
    return {dx, sdyx, sdy, torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

void set_norm_reducer(NormReducer r) { reducer() = std::move(r); }
bool norm_reducer_set() { return static_cast<bool>(reducer()); }

torch::Tensor sync_batch_norm(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                              torch::Tensor& running_mean, torch::Tensor& running_var, double momentum, double eps) {
  NE_CHECK(reducer(), Error, "sync_batch_norm without a reducer");
  return SyncBatchNormFn::apply(x, weight, bias, running_mean, running_var, momentum, eps);
}

template <int D>
void BatchNormNdImpl<D>::reset() {
  const auto n = options.num_features();
  NE_CHECK(options.affine() && options.track_running_stats(), Error,
           "ne::models::BatchNorm supports affine layers with running statistics only");
  weight = this->register_parameter("weight", torch::ones({n}));
  bias = this->register_parameter("bias", torch::zeros({n}));
  running_mean = this->register_buffer("running_mean", torch::zeros({n}));
  running_var = this->register_buffer("running_var", torch::ones({n}));
  num_batches_tracked = this->register_buffer("num_batches_tracked", torch::tensor(0, torch::dtype(torch::kLong)));
}

template <int D>
torch::Tensor BatchNormNdImpl<D>::forward(const torch::Tensor& x) {
  NE_CHECK(D == 2 ? x.dim() == 4 : (x.dim() == 2 || x.dim() == 3), Error, "BatchNorm{}d: expected a {} input, got {}-D", D,
           D == 2 ? "4-D" : "2-D or 3-D", x.dim());
  // bf16 / fp16 input (autocast) on the CPU: normalised in fp32 and handed on in the input's
  // precision. LibTorch 1.13's CPU batch norm on bf16 input is correct, but its backward is ~4x
  // slower than fp32's (docs/perf.md, issue 30); the two casts cost less.
  const bool low = x.device().is_cpu() && (x.scalar_type() == torch::kBFloat16 || x.scalar_type() == torch::kHalf);
  const auto xin = low ? x.to(torch::kFloat) : x;
  const bool train = this->is_training();
  double momentum = options.momentum().value_or(0.0);
  torch::Tensor y;
  if (train) {
    num_batches_tracked.add_(1);
    if (!options.momentum().has_value()) momentum = 1.0 / num_batches_tracked.template item<double>();  // cumulative average
  }
  if (train && reducer())
    y = sync_batch_norm(xin, weight, bias, running_mean, running_var, momentum, options.eps());
  else
    y = torch::batch_norm(xin, weight, bias, running_mean, running_var, train, momentum, options.eps(),
                          at::globalContext().userEnabledCuDNN());
  return low ? y.to(x.scalar_type()) : y;
}

template class BatchNormNdImpl<1>;
template class BatchNormNdImpl<2>;

}  // namespace ne::models
