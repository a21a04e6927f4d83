#include "models/trunk.h"

#include <torch/torch.h>

#include <cmath>

#include "common/error.h"
#include "models/init.h"
#include "models/autocast.h"
#include "models/macs.h"
#include "models/recompute.h"

namespace ne::models {

TcnGcnUnitImpl::TcnGcnUnitImpl(std::shared_ptr<GraphConvImpl> gcn, int64_t in, int64_t out, int64_t stride,
                               bool res, bool separate_tcn_bias)
    : gcn1(std::move(gcn)), has_residual(res) {
  register_module("gcn1", gcn1);
  tcn1 = register_module("tcn1", MsTcn(out, stride, separate_tcn_bias));
  if (res && !(in == out && stride == 1)) residual = register_module("residual", UnitTcn(in, out, 1, stride));
}

torch::Tensor TcnGcnUnitImpl::forward(torch::Tensor x) {
  // --recompute (models/recompute.h): only x is kept for the backward pass, which runs the unit again
  return recomputed(*this, [this](const torch::Tensor& t) { return forward_unit(t); }, x);
}

torch::Tensor TcnGcnUnitImpl::forward_unit(const torch::Tensor& x) {
  auto y = tcn1(gcn1->forward(x));
  if (has_residual) {
    if (residual) {
      add_macs(y.size(0) * y.size(2) * y.size(3) * x.size(1) * y.size(1));
      y = y + residual(x);
    } else {
      y = y + x;
    }
  }
  return torch::relu_(y);
}

torch::Tensor apply_data_bn(BatchNorm1d& bn, const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 5, "expected input (N, C, T, V, M), got ", x.sizes());
  const int64_t n = x.size(0), c = x.size(1), t = x.size(2), v = x.size(3), m = x.size(4);
  TORCH_CHECK(bn->options.num_features() == m * v * c, "input (N, C, T, V, M) = ", x.sizes(), " does not fit data_bn with ",
              bn->options.num_features(), " = M*V*C channels");
  auto y = x.permute({0, 4, 3, 1, 2}).contiguous().view({n, m * v * c, t});
  y = bn(y);
  return y.view({n, m, v, c, t}).permute({0, 1, 3, 4, 2}).contiguous().view({n * m, c, t, v});
}

TrunkClassifierImpl::TrunkClassifierImpl(const TrunkOptions& o, const GcnMaker& gcn) : opt(o) {
  NE_CHECK(o.base_channels >= 4 && o.base_channels % 4 == 0, ConfigError,
           "base_channels must be a positive multiple of 4, got {}", o.base_channels);
  data_bn = register_module("data_bn", BatchNorm1d(o.persons * o.in_channels * o.num_joints));
  const int64_t b = o.base_channels;
  struct Spec {
    int64_t in, out, stride;
    bool residual;
  };
  const Spec specs[10] = {{o.in_channels, b, 1, false}, {b, b, 1, true},         {b, b, 1, true},
                          {b, b, 1, true},              {b, 2 * b, 2, true},     {2 * b, 2 * b, 1, true},
                          {2 * b, 2 * b, 1, true},      {2 * b, 4 * b, 2, true}, {4 * b, 4 * b, 1, true},
                          {4 * b, 4 * b, 1, true}};
  for (int i = 0; i < 10; ++i) {
    const auto& s = specs[i];
    layers.push_back(register_module("l" + std::to_string(i + 1),
                                     TcnGcnUnit(gcn(i + 1, s.in, s.out), s.in, s.out, s.stride, s.residual,
                                                o.separate_tcn_bias)));
  }
  fc = register_module("fc", torch::nn::Linear(4 * b, o.num_classes));
  drop_out = register_module("drop_out", torch::nn::Dropout(o.dropout));
  {
    torch::NoGradGuard ng;
    fc->weight.normal_(0.0, std::sqrt(2.0 / static_cast<double>(o.num_classes)));
  }
  bn_init(data_bn, 1.0);
}

torch::Tensor TrunkClassifierImpl::forward_features(torch::Tensor x) {
  const int64_t n = x.size(0), m = x.size(4);
  TORCH_CHECK(x.size(1) == opt.in_channels && x.size(3) == opt.num_joints && m == opt.persons,
              "expected input (N, C=", opt.in_channels, ", T, V=", opt.num_joints, ", M=", opt.persons, "), got ",
              x.sizes());
  AutocastScope mixed(x);  // the process's precision (models/autocast.h); fp32 out
  auto y = to_autocast_dtype(apply_data_bn(data_bn, x));  // bf16 from the first layer on (autocast)
  for (auto& l : layers) y = l(y);
  return to_fp32(y.view({n, m, y.size(1), -1}).mean(3).mean(1));
}

torch::Tensor TrunkClassifierImpl::classify(torch::Tensor f) {
  add_macs(f.size(0) * f.size(1) * opt.num_classes);
  AutocastScope mixed(f);
  if (opt.dropout > 0) f = drop_out(f);
  return to_fp32(fc(f));
}

torch::Tensor TrunkClassifierImpl::forward(torch::Tensor x) { return classify(forward_features(x)); }

}  // namespace ne::models
