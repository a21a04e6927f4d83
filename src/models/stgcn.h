#pragma once
// ST-GCN (yysijie/st-gcn net/st_gcn.py `Model`, layout ntu-rgb+d, strategy spatial, 10 blocks,
// edge importance on). NTU-60: 3,098,832 parameters. State-dict names: A (buffer), data_bn.*,
// st_gcn_networks.<i>.{gcn.conv, tcn.{0,2,3}, residual.{0,1}}.*, edge_importance.<i>, fcn.*.
#include <torch/torch.h>

#include "common/skeleton_layout.h"
#include "models/classifier.h"
#include "models/sync_norm.h"

namespace ne::models {

struct StGcnOptions {
  int64_t in_channels = 3;
  int64_t num_classes = 60;
  int64_t persons = 2;
  int64_t base_channels = 64;
  double dropout = 0.0;  // inside every block after the first (reference recipe: 0.5)
};

struct StGcnBlockImpl : torch::nn::Module {
  StGcnBlockImpl(int64_t in, int64_t out, int64_t kernels, int64_t stride, bool residual, double dropout);
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& A);  // (N', C_in, T, V) -> (N', C_out, T/s, V)
  torch::nn::Conv2d gcn_conv{nullptr};  // registered as gcn.conv
  torch::nn::Sequential tcn{nullptr}, residual{nullptr};
  int64_t kernels, out_channels;
  bool has_residual;
};
TORCH_MODULE(StGcnBlock);

struct StGcnImpl : ClassifierImpl {
  StGcnImpl(const StGcnOptions& o, const SkeletonLayout& layout);
  torch::Tensor forward(torch::Tensor x) override;           // (N, C, T, V, M) -> (N, K)
  torch::Tensor forward_features(torch::Tensor x) override;  // (N, C, T, V, M) -> (N, 4*base)
  torch::Tensor classify(torch::Tensor f) override;          // (N, 4*base) -> (N, K); fcn is a 1x1 conv
  int64_t feature_dim() const override { return 4 * opt.base_channels; }
  StGcnOptions opt;
  int64_t num_joints;
  torch::Tensor A;
  BatchNorm1d data_bn{nullptr};
  std::vector<StGcnBlock> blocks;
  std::vector<torch::Tensor> edge_importance;
  torch::nn::Conv2d fcn{nullptr};
};
TORCH_MODULE(StGcn);
using STGCN = StGcn;

}  // namespace ne::models
