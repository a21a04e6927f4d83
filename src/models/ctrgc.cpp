#include "models/ctrgc.h"

#include <torch/torch.h>

#include <algorithm>

#include "models/autocast.h"
#include "models/init.h"
#include "models/macs.h"
#include "models/topo_product.h"

namespace ne::models {

CtrgcImpl::CtrgcImpl(int64_t in, int64_t out)
    : in_channels(in), out_channels(out), rel_channels(in == 3 || in == 9 ? 8 : std::max<int64_t>(1, in / 8)) {
  TORCH_CHECK(rel_channels > 0, "CTRGC: in_channels ", in, " gives 0 relation channels (need >= 8)");
  conv1 = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, rel_channels, 1)));
  conv2 = register_module("conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, rel_channels, 1)));
  conv3 = register_module("conv3", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1)));
  conv4 = register_module("conv4", torch::nn::Conv2d(torch::nn::Conv2dOptions(rel_channels, out, 1)));
  reinit_convs_bns(*this);
}

torch::Tensor CtrgcImpl::forward(torch::Tensor x, torch::Tensor A, torch::Tensor alpha) {
  auto x1 = conv1(x).mean(-2), x2 = conv2(x).mean(-2), x3 = conv3(x);
  auto rel = torch::tanh(x1.unsqueeze(-1) - x2.unsqueeze(-2));
  auto topo = conv4(rel) * alpha + A.unsqueeze(0).unsqueeze(0);
  return torch::einsum("ncuv,nctv->nctu", {topo, x3});
}

UnitGcnImpl::UnitGcnImpl(int64_t in, int64_t out, torch::Tensor A, bool residual_)
    : in_channels(in), out_channels(out), num_subset(A.size(0)), residual(residual_) {
  for (int64_t k = 0; k < num_subset; ++k) convs->push_back(Ctrgc(in, out));
  register_module("convs", convs);
  if (residual && in != out) {
    down = register_module("down", torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1)),
                                                          BatchNorm2d(out)));
  }
  PA = register_parameter("PA", A.to(torch::kFloat32).clone());
  alpha = register_parameter("alpha", torch::zeros({1}));
  bn = register_module("bn", BatchNorm2d(out));
  reinit_convs_bns(*this);
  bn_init(bn, 1e-6);
}

torch::Tensor UnitGcnImpl::down_forward(const torch::Tensor& x) {
  if (!residual) return {};
  if (!down) return x;
  auto* c = down->ptr(0)->as<torch::nn::Conv2dImpl>();
  auto* b = down->ptr(1)->as<BatchNorm2dImpl>();
  add_macs(x.size(0) * x.size(2) * x.size(3) * in_channels * out_channels);
  if (!is_training()) {
    auto [w, bb] = fold_bn(c->weight, c->bias, *b);
    return torch::conv2d(x, w, bb);
  }
  return down->forward(x);
}

torch::Tensor UnitGcnImpl::forward_reference(torch::Tensor x) {
  torch::Tensor y;
  for (int64_t k = 0; k < num_subset; ++k) {
    auto z = convs[k]->as<CtrgcImpl>()->forward(x, PA[k], alpha);
    y = y.defined() ? y + z : z;
  }
  y = bn(y);
  auto d = down_forward(x);
  if (d.defined()) y = y + d;
  return torch::relu(y);
}

torch::Tensor UnitGcnImpl::forward(torch::Tensor x) {
  const int64_t n = x.size(0), t = x.size(2), v = x.size(3), c = out_channels;
  auto* c0 = convs[0]->as<CtrgcImpl>();
  const int64_t r = c0->rel_channels;
  // conv1/conv2 of every subset on the temporal mean: (N', 2KR, V).
  std::vector<torch::Tensor> w12, b12, w3, b3;
  for (int64_t k = 0; k < num_subset; ++k) {
    auto* g = convs[k]->as<CtrgcImpl>();
    w12.push_back(g->conv1->weight);
    w12.push_back(g->conv2->weight);
    b12.push_back(g->conv1->bias);
    b12.push_back(g->conv2->bias);
    w3.push_back(g->conv3->weight);
    b3.push_back(g->conv3->bias);
  }
  auto xm = x.mean(2);  // (N', C_in, V)
  auto ab = torch::conv1d(xm, torch::cat(w12).squeeze(-1), torch::cat(b12));  // (N', 2KR, V)
  // conv3 of all subsets at once, output channels interleaved (c, k) so that each (n, c) owns
  // a contiguous (K, T, V) block for the topology product.
  auto w3i = torch::stack(w3, 1).reshape({c * num_subset, in_channels, 1, 1});
  auto b3i = torch::stack(b3, 1).reshape({c * num_subset});
  auto f = torch::conv2d(x, w3i, b3i).view({n, c, num_subset, t, v});
  std::vector<torch::Tensor> topos;
  // Under autocast, alpha scales conv4's weights instead of its (N', C, V, V) output: the same
  // product, without a multiply over the output that autograd would keep (for alpha's gradient)
  // beside the topologies the product keeps. fp32 keeps the reference order, bit for bit.
  const bool mixed = autocast_on(alpha);
  for (int64_t k = 0; k < num_subset; ++k) {
    auto* g = convs[k]->as<CtrgcImpl>();
    auto a = ab.narrow(1, 2 * k * r, r), b = ab.narrow(1, (2 * k + 1) * r, r);
    auto rel = torch::tanh(a.unsqueeze(-1) - b.unsqueeze(-2));  // (N', R, V, V)
    if (mixed)
      topos.push_back(torch::conv2d(rel, g->conv4->weight * alpha, g->conv4->bias * alpha) + PA[k]);
    else
      topos.push_back(torch::conv2d(rel, g->conv4->weight, g->conv4->bias) * alpha + PA[k]);  // (N', C, V, V)
  }
  // y[n, c, t, u] = sum_k sum_v f[n, c, k, t, v] * topo_k[n, c, u, v]
  auto y = topo_product(f.view({n * c, num_subset, t, v}), torch::stack(topos, 2).view({n * c, num_subset, v, v}));
  // MACs as the reference evaluates them (conv1/conv2 at every frame).
  add_macs(num_subset * n * (2 * r * in_channels * t * v + c * in_channels * t * v + c * r * v * v + c * t * v * v));
  y = to_autocast_dtype(bn(y.view({n, c, t, v})));  // the kernels' fp32 back to bf16 under autocast
  auto d = down_forward(x);
  if (d.defined()) y = y + d;
  return torch::relu_(y);
}

}  // namespace ne::models
