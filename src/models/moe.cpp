#include "models/moe.h"

#include <torch/torch.h>

#include "common/error.h"
#include "models/autocast.h"
#include "models/graph.h"
#include "models/init.h"
#include "models/trunk.h"

namespace ne::models {

GateImpl::GateImpl(const GateOptions& o, const SkeletonLayout& layout) : opt(o) {
  const auto A = ctrgcn_graph(layout);
  const int64_t b = o.base_channels;
  data_bn = register_module("data_bn", BatchNorm1d(o.persons * o.in_channels * layout.num_joints));
  l1 = register_module("l1", TcnGcnUnit(std::make_shared<UnitGcnImpl>(o.in_channels, b, A), o.in_channels, b, 1, false, false));
  l2 = register_module("l2", TcnGcnUnit(std::make_shared<UnitGcnImpl>(b, 2 * b, A), b, 2 * b, 2, true, false));
  drop_out = register_module("drop_out", torch::nn::Dropout(o.dropout));
  fc = register_module("fc", torch::nn::Linear(2 * b, o.num_experts));  // PyTorch default init
  bn_init(data_bn, 1.0);
}

torch::Tensor GateImpl::forward(torch::Tensor x) {
  TORCH_CHECK(x.dim() == 5 && x.size(1) == opt.in_channels && x.size(4) == opt.persons,
              "gate: expected (N, ", opt.in_channels, ", T, V, M=", opt.persons, "), got ", x.sizes());
  const int64_t n = x.size(0), m = x.size(4);
  torch::Tensor logits;
  {
    AutocastScope mixed(x);  // the process's precision (models/autocast.h); the softmax in fp32
    auto y = apply_data_bn(data_bn, x);
    y = l1->as<TcnGcnUnitImpl>()->forward(y);
    y = l2->as<TcnGcnUnitImpl>()->forward(y);
    y = y.view({n, m, y.size(1), -1}).mean(3).mean(1);
    logits = to_fp32(fc(drop_out(y)));
  }
  return torch::softmax(logits, 1);
}

MoEImpl::MoEImpl(std::vector<Classifier> ex, std::vector<std::string> n, Gate g, MoeFuse f)
    : names(std::move(n)), gate(std::move(g)), fuse(f) {
  NE_CHECK(!ex.empty() && ex.size() == names.size() && static_cast<int64_t>(ex.size()) == gate->opt.num_experts, Error,
           "moe: {} experts, {} names, a gate with {} outputs", ex.size(), names.size(), gate->opt.num_experts);
  for (std::size_t k = 0; k < ex.size(); ++k) experts.push_back(register_module("expert_" + names[k], std::move(ex[k])));
  register_module("gate", gate);
  set_experts_frozen(true);
}

void MoEImpl::set_experts_frozen(bool frozen) {
  frozen_ = frozen;
  for (auto& e : experts) {
    for (auto& p : e->parameters()) p.set_requires_grad(!frozen);
    e->train(frozen ? false : is_training());
  }
}

void MoEImpl::train(bool on) {
  torch::nn::Module::train(on);
  if (frozen_)
    for (auto& e : experts) e->eval();
}

MoeOutput MoEImpl::forward(const std::vector<torch::Tensor>& xs) {
  auto w = gate_weights(xs);
  std::vector<torch::Tensor> logits;
  for (std::size_t k = 0; k < experts.size(); ++k) logits.push_back(expert_logits(static_cast<int>(k), xs.at(k)));
  return fuse_outputs(logits, w);
}

torch::Tensor MoEImpl::gate_weights(const std::vector<torch::Tensor>& xs) {
  TORCH_CHECK(xs.size() == experts.size(), "moe: ", xs.size(), " inputs for ", experts.size(), " experts");
  return gate(torch::cat(xs, 1));  // (N, E)
}

torch::Tensor MoEImpl::expert_logits(int k, const torch::Tensor& x) {
  if (frozen_) {
    torch::NoGradGuard ng;
    return experts[k]->forward(x);
  }
  return experts[k]->forward(x);
}

MoeOutput MoEImpl::fuse_outputs(const std::vector<torch::Tensor>& logits, const torch::Tensor& w) const {
  auto stacked = torch::stack(logits, 1);  // (N, E, K)
  torch::Tensor fused;
  if (fuse == MoeFuse::logits)
    fused = (stacked * w.unsqueeze(-1)).sum(1);
  else
    fused = torch::logsumexp(torch::log_softmax(stacked, -1) + torch::log(w).unsqueeze(-1), 1);  // log sum_k w_k p_k
  return {fused, w};
}

}  // namespace ne::models
