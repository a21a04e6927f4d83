#include "models/stgcn.h"

#include <torch/torch.h>

#include "models/autocast.h"
#include "models/graph.h"
#include "models/macs.h"
#include "models/recompute.h"

namespace ne::models {

StGcnBlockImpl::StGcnBlockImpl(int64_t in, int64_t out, int64_t kernels_, int64_t stride, bool res, double dropout)
    : kernels(kernels_), out_channels(out), has_residual(res) {
  auto gcn = register_module("gcn", std::make_shared<torch::nn::Module>());
  gcn_conv = gcn->register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out * kernels, 1)));
  tcn = register_module(
      "tcn", torch::nn::Sequential(BatchNorm2d(out), torch::nn::ReLU(),
                                   torch::nn::Conv2d(torch::nn::Conv2dOptions(out, out, {9, 1}).stride({stride, 1}).padding({4, 0})),
                                   BatchNorm2d(out), torch::nn::Dropout(dropout)));
  if (res && !(in == out && stride == 1))
    residual = register_module("residual", torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1).stride({stride, 1})),
                                                                  BatchNorm2d(out)));
}

torch::Tensor StGcnBlockImpl::forward(torch::Tensor x, const torch::Tensor& A) {
  const int64_t n = x.size(0), t = x.size(2), v = x.size(3), cin = x.size(1);
  auto y = gcn_conv(x).view({n, kernels, out_channels, t, v});
  y = torch::einsum("nkctv,kvw->nctw", {y, A});
  y = tcn->forward(y);
  add_macs(n * t * v * (cin * kernels * out_channels + kernels * out_channels * v) +
           y.size(2) * n * v * out_channels * out_channels * 9);
  if (has_residual) {
    if (residual) {
      add_macs(n * y.size(2) * v * cin * out_channels);
      y = y + residual->forward(x);
    } else {
      y = y + x;
    }
  }
  return torch::relu_(y);
}

StGcnImpl::StGcnImpl(const StGcnOptions& o, const SkeletonLayout& layout) : opt(o), num_joints(layout.num_joints) {
  A = register_buffer("A", stgcn_graph(layout));
  const int64_t k = A.size(0), b = o.base_channels;
  data_bn = register_module("data_bn", BatchNorm1d(o.in_channels * num_joints));
  auto nets = register_module("st_gcn_networks", torch::nn::ModuleList());
  struct Spec {
    int64_t in, out, stride;
    bool residual;
    double dropout;
  };
  const double d = o.dropout;
  const Spec specs[10] = {{o.in_channels, b, 1, false, 0.0}, {b, b, 1, true, d},         {b, b, 1, true, d},
                          {b, b, 1, true, d},                {b, 2 * b, 2, true, d},     {2 * b, 2 * b, 1, true, d},
                          {2 * b, 2 * b, 1, true, d},        {2 * b, 4 * b, 2, true, d}, {4 * b, 4 * b, 1, true, d},
                          {4 * b, 4 * b, 1, true, d}};
  for (const auto& s : specs) {
    blocks.push_back(StGcnBlock(s.in, s.out, k, s.stride, s.residual, s.dropout));
    nets->push_back(blocks.back());
  }
  auto imp = register_module("edge_importance", torch::nn::ParameterList());
  for (size_t i = 0; i < blocks.size(); ++i) {
    imp->append(torch::ones(A.sizes(), torch::requires_grad()));
  }
  // ParameterList stores its own handles; take them so our copies alias the registered ones.
  edge_importance.clear();
  for (auto& p : imp->named_parameters(false)) edge_importance.push_back(p.value());
  fcn = register_module("fcn", torch::nn::Conv2d(torch::nn::Conv2dOptions(4 * b, o.num_classes, 1)));
}

torch::Tensor StGcnImpl::forward_features(torch::Tensor x) {
  TORCH_CHECK(x.dim() == 5 && x.size(1) == opt.in_channels && x.size(3) == num_joints && x.size(4) == opt.persons,
              "expected input (N, C=", opt.in_channels, ", T, V=", num_joints, ", M=", opt.persons, "), got ", x.sizes());
  const int64_t n = x.size(0), c = x.size(1), t = x.size(2), v = x.size(3), m = x.size(4);
  AutocastScope mixed(x);  // the process's precision (models/autocast.h); fp32 out
  // data_bn shares statistics across persons: (N*M, V*C, T).
  auto y = data_bn(x.permute({0, 4, 3, 1, 2}).contiguous().view({n * m, v * c, t}));
  y = y.view({n, m, v, c, t}).permute({0, 1, 3, 4, 2}).contiguous().view({n * m, c, t, v});
  for (size_t i = 0; i < blocks.size(); ++i) {
    auto block = [this, i](const torch::Tensor& t) { return blocks[i]->forward(t, A * edge_importance[i]); };
    // --recompute: a block with dropout would draw other masks the second time, so it runs as is
    y = i > 0 && opt.dropout > 0 ? block(y) : recomputed(*blocks[i], block, y);
  }
  // global average pool over (T, V), then mean over persons
  return to_fp32(y.mean({2, 3}).view({n, m, -1}).mean(1));
}

torch::Tensor StGcnImpl::classify(torch::Tensor f) {
  add_macs(f.size(0) * f.size(1) * opt.num_classes);
  AutocastScope mixed(f);
  return to_fp32(fcn(f.view({f.size(0), f.size(1), 1, 1})).view({f.size(0), -1}));
}

torch::Tensor StGcnImpl::forward(torch::Tensor x) { return classify(forward_features(x)); }

}  // namespace ne::models
