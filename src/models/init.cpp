#include "models/init.h"

#include <torch/torch.h>

namespace ne::models {

void conv_init(torch::nn::Conv2d& conv) {
  torch::NoGradGuard ng;
  torch::nn::init::kaiming_normal_(conv->weight, 0.0, torch::kFanOut);
  if (conv->bias.defined()) conv->bias.zero_();
}

void bn_init(BatchNorm2d& bn, double scale) {
  torch::NoGradGuard ng;
  bn->weight.fill_(scale);
  bn->bias.zero_();
}

void bn_init(BatchNorm1d& bn, double scale) {
  torch::NoGradGuard ng;
  bn->weight.fill_(scale);
  bn->bias.zero_();
}

namespace {
// Kaiming fan_out / zero bias for every Conv2d under m; bn_weight(w) sets every BatchNorm2d weight.
template <class BnWeight>
void init_convs_bns(torch::nn::Module& m, BnWeight bn_weight) {
  torch::NoGradGuard ng;
  for (auto& sub : m.modules(/*include_self=*/false)) {
    if (auto* c = sub->as<torch::nn::Conv2dImpl>()) {
      torch::nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut);
      if (c->bias.defined()) c->bias.zero_();
    } else if (auto* b = sub->as<BatchNorm2dImpl>()) {
      bn_weight(b->weight);
      b->bias.zero_();
    }
  }
}
}  // namespace

void mstcn_weights_init(torch::nn::Module& m) {
  init_convs_bns(m, [](torch::Tensor& w) { w.normal_(1.0, 0.02); });
}

void reinit_convs_bns(torch::nn::Module& m) {
  init_convs_bns(m, [](torch::Tensor& w) { w.fill_(1.0); });
}

std::pair<torch::Tensor, torch::Tensor> fold_bn(const torch::Tensor& w, const torch::Tensor& b,
                                                const BatchNorm2dImpl& bn) {
  auto scale = bn.weight / torch::sqrt(bn.running_var + bn.options.eps());
  auto shape = std::vector<int64_t>(w.dim(), 1);
  shape[0] = -1;
  auto w2 = w * scale.view(shape);
  auto b0 = b.defined() ? b : torch::zeros_like(bn.running_mean);
  auto b2 = (b0 - bn.running_mean) * scale + bn.bias;
  return {w2, b2};
}

}  // namespace ne::models
