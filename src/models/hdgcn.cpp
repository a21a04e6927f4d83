#include "models/hdgcn.h"

#include <torch/torch.h>

#include <algorithm>

#include "models/graph.h"
#include "models/init.h"
#include "models/macs.h"

namespace ne::models {

EdgeConvImpl::EdgeConvImpl(int64_t in, int64_t out, int64_t k_) : k(k_) {
  conv = register_module(
      "conv", torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(2 * in, out, 1).bias(false)),
                                    BatchNorm2d(out),
                                    torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.2))));
  reinit_convs_bns(*this);
}

torch::Tensor EdgeConvImpl::forward_nv(const torch::Tensor& x) {
  const int64_t n = x.size(0), c = x.size(1), v = x.size(2), kk = std::min<int64_t>(k, v);
  // k nearest in feature space (squared distance, self included): largest of -|xi - xj|^2
  auto inner = -2 * torch::matmul(x.transpose(2, 1), x);  // (N, V, V)
  auto xx = (x * x).sum(1, true);                          // (N, 1, V)
  auto pd = -xx - inner - xx.transpose(2, 1);
  auto idx = std::get<1>(pd.topk(kk, -1));                 // (N, V, k)
  auto base = torch::arange(n, idx.options()).view({-1, 1, 1}) * v;
  auto xt = x.transpose(1, 2).contiguous();                // (N, V, C)
  auto feat = xt.view({n * v, c}).index_select(0, (idx + base).view({-1})).view({n, v, kk, c});
  auto ctr = xt.unsqueeze(2).expand({n, v, kk, c});
  auto f = torch::cat({feat - ctr, ctr}, 3).permute({0, 3, 1, 2});  // (N, 2C, V, k)
  auto* cv = conv->ptr(0)->as<torch::nn::Conv2dImpl>();
  add_macs(n * v * kk * 2 * c * cv->options.out_channels() + n * v * v * c);
  return std::get<0>(conv->forward(f).max(-1));
}

torch::Tensor EdgeConvImpl::forward(torch::Tensor x) {
  const int64_t t = x.size(2);
  auto y = forward_nv(x.mean(-2));
  return y.unsqueeze(2).expand({y.size(0), y.size(1), t, y.size(2)});
}

AhaImpl::AhaImpl(int64_t channels, const std::vector<std::vector<int>>& groups) {
  const int64_t inter = channels / 4, layers = static_cast<int64_t>(groups.size()) - 1;
  for (int64_t i = 0; i < layers; ++i) {
    std::vector<int64_t> j(groups[i].begin(), groups[i].end());
    j.insert(j.end(), groups[i + 1].begin(), groups[i + 1].end());
    layer_joints.push_back(torch::tensor(j, torch::kInt64));
  }
  conv_down = register_module("conv_down", torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, inter, 1)),
                                                                  BatchNorm2d(inter), torch::nn::ReLU()));
  edge_conv = register_module("edge_conv", EdgeConv(inter, inter, std::min<int64_t>(3, layers)));
  aggregate = register_module("aggregate", torch::nn::Conv1d(torch::nn::Conv1dOptions(inter, channels, 1)));
}

torch::Tensor AhaImpl::forward(torch::Tensor x) {
  const int64_t n = x.size(0), c = x.size(1), l = x.size(2), v = x.size(4);
  auto xt = conv_down->forward(std::get<0>(x.max(-2)));  // (N, C/4, L, V)
  add_macs(n * l * v * c * (c / 4) + n * l * (c / 4) * c);
  std::vector<torch::Tensor> s;
  for (int64_t i = 0; i < l; ++i) s.push_back(xt.select(2, i).index_select(2, layer_joints[i].to(x.device())).mean(-1, true));
  auto att = aggregate(edge_conv->forward_nv(torch::cat(s, 2))).view({n, c, l, 1, 1});
  return (x * torch::sigmoid(att)).sum(2);
}

HdGconvImpl::HdGconvImpl(int64_t in, int64_t out, torch::Tensor A, const std::vector<std::vector<int>>& groups, bool att)
    : num_layers(A.size(0)), num_subset(A.size(1)), in_channels(in), out_channels(out) {
  const int64_t inter = out / (num_subset + 1);
  PA = register_parameter("PA", A.to(torch::kFloat32).clone());
  for (int64_t i = 0; i < num_layers; ++i) {
    conv_down->push_back(torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, inter, 1)),
                                               BatchNorm2d(inter), torch::nn::ReLU()));
    torch::nn::ModuleList d;
    for (int64_t j = 0; j < num_subset; ++j)
      d->push_back(torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(inter, inter, 1)),
                                         BatchNorm2d(inter)));
    d->push_back(EdgeConv(inter, inter, 5));
    conv->push_back(d);
  }
  register_module("conv_down", conv_down);
  register_module("conv", conv);
  if (att) aha = register_module("aha", Aha(out, groups));
  if (in != out)
    down = register_module("down", torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1)),
                                                          BatchNorm2d(out)));
  bn = register_module("bn", BatchNorm2d(out));
  reinit_convs_bns(*this);
  bn_init(bn, 1e-6);
}

torch::Tensor HdGconvImpl::forward(torch::Tensor x) {
  const int64_t n = x.size(0), t = x.size(2), v = x.size(3);
  const int64_t inter = out_channels / (num_subset + 1);
  std::vector<torch::Tensor> outs;
  for (int64_t i = 0; i < num_layers; ++i) {
    auto xd = conv_down[i]->as<torch::nn::SequentialImpl>()->forward(x);  // (N', inter, T, V)
    auto* li = conv[i]->as<torch::nn::ModuleListImpl>();
    std::vector<torch::Tensor> y;
    for (int64_t j = 0; j < num_subset; ++j) {
      auto z = torch::matmul(xd, PA[i][j].t());  // out[v] = sum_u x[u] A[v, u]
      y.push_back(li->ptr(j)->as<torch::nn::SequentialImpl>()->forward(z));
    }
    y.push_back(li->ptr(num_subset)->as<EdgeConvImpl>()->forward(xd));
    outs.push_back(torch::cat(y, 1));
  }
  add_macs(num_layers * n * t * v * (in_channels * inter + num_subset * (inter * v + inter * inter)));
  auto o = torch::stack(outs, 2);  // (N', C, L, T, V)
  o = aha ? aha(o) : o.sum(2);
  o = bn(o);
  if (down) {
    add_macs(n * t * v * in_channels * out_channels);
    o = o + down->forward(x);
  } else {
    o = o + x;
  }
  return torch::relu_(o);
}

HdGcnImpl::HdGcnImpl(const TrunkOptions& o, const SkeletonLayout& layout, int com)
    : TrunkClassifierImpl(o, [&](int unit, int64_t in, int64_t out) {
        auto g = hdgcn_groups(layout, com);
        return std::static_pointer_cast<GraphConvImpl>(
            std::make_shared<HdGconvImpl>(in, out, hdgcn_graph(layout, g.groups), g.groups, unit != 1));
      }) {
  auto g = hdgcn_groups(layout, com);
  groups_source = g.source;
  num_layers = static_cast<int64_t>(g.groups.size()) - 1;
}

std::vector<std::pair<std::string, std::string>> HdGcnImpl::state_dict_aliases() const {
  std::vector<std::pair<std::string, std::string>> a;
  for (int i = 1; i <= 10; ++i) {
    const std::string p = "l" + std::to_string(i) + ".gcn1.";
    a.emplace_back(p + "conv_d.", p + "conv." + std::to_string(num_layers - 1) + ".");
  }
  return a;
}

}  // namespace ne::models
