#pragma once
// Temporal blocks shared by CTR-GCN, HD-GCN and the CM-MoE gate: unit_tcn (conv + BN, used for
// the unit-level residual), TemporalConv and the multi-scale temporal convolution (MSTCN).
// State-dict names follow the official modules (conv.*, bn.*, branches.<i>.<j>.*).
#include <torch/torch.h>
#include "models/sync_norm.h"

namespace ne::models {

// Conv (k x 1, stride s) + BN; conv_init + BN weight 1. Input (N, C_in, T, V) -> (N, C_out, T/s, V).
struct UnitTcnImpl : torch::nn::Module {
  UnitTcnImpl(int64_t in, int64_t out, int64_t kernel, int64_t stride);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::Conv2d conv{nullptr};
  BatchNorm2d bn{nullptr};
  int64_t stride, pad;
};
TORCH_MODULE(UnitTcn);

// Temporal conv (k x 1, dilation d, stride s) + BN. HD-GCN keeps the conv bias as a separate
// (1, C, 1, 1) parameter named `bias` (separate_bias = true).
struct TemporalConvImpl : torch::nn::Module {
  TemporalConvImpl(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t dilation, bool separate_bias);
  torch::Tensor forward(torch::Tensor x);
  // Conv with the BN folded in (eval statistics).
  torch::Tensor forward_folded(const torch::Tensor& x);
  torch::Tensor bias;  // only with separate_bias
  torch::nn::Conv2d conv{nullptr};
  BatchNorm2d bn{nullptr};
  int64_t stride, pad, dilation;
};
TORCH_MODULE(TemporalConv);

// MSTCN with in = out = C, kernel 5, dilations {1, 2}: 4 branches of C/4 channels
// (1x1 conv-BN-ReLU-tconv(d=1); same with d=2; 1x1 conv-BN-ReLU-maxpool(3)-BN; 1x1 conv stride s
// + BN), concatenated, no internal residual. Input (N, C, T, V) -> (N, C, T/s, V).
struct MsTcnImpl : torch::nn::Module {
  MsTcnImpl(int64_t channels, int64_t stride, bool separate_bias);
  torch::Tensor forward(torch::Tensor x);
  // The straightforward per-branch evaluation (mirrors the Python code), for tests.
  torch::Tensor forward_reference(torch::Tensor x);
  torch::nn::ModuleList branches;
  int64_t channels, branch_channels, stride;
};
TORCH_MODULE(MsTcn);

}  // namespace ne::models
