#pragma once
// Initialisation helpers with the reference repositories' semantics.
#include <torch/torch.h>
#include "models/sync_norm.h"

namespace ne::models {

// conv_init: Kaiming-normal (fan_out, gain sqrt 2) weight, zero bias.
void conv_init(torch::nn::Conv2d& conv);
// bn_init: constant weight, zero bias.
void bn_init(BatchNorm2d& bn, double scale);
void bn_init(BatchNorm1d& bn, double scale);
// weights_init of the MSTCN: every Conv2d Kaiming fan_out / zero bias and every BatchNorm2d
// weight ~ N(1, 0.02), bias 0, applied to all submodules of m.
void mstcn_weights_init(torch::nn::Module& m);
// Re-applies conv_init to every Conv2d and bn_init(1) to every BatchNorm2d under m (the
// `for m in self.modules()` loops of unit_gcn / CTRGC / HD_Gconv / EdgeConv).
void reinit_convs_bns(torch::nn::Module& m);

// Folds an eval-mode BatchNorm into the preceding (weight, bias): returns (w', b').
std::pair<torch::Tensor, torch::Tensor> fold_bn(const torch::Tensor& w, const torch::Tensor& b,
                                                const BatchNorm2dImpl& bn);

}  // namespace ne::models
