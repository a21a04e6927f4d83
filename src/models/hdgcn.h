#pragma once
// HD-GCN (Jho-Yonsei/HD-GCN model/HDGCN.py `Model`): the CTR-GCN trunk with hierarchically
// decomposed graph convolutions (HD_Gconv), EdgeConv branches and attention-guided hierarchy
// aggregation (A-HA) in l2..l10. NTU-60: 1,659,980 parameters.
// The official module registers each HD_Gconv's last `conv_d` list a second time, so its
// state_dict holds `l<i>.gcn1.conv_d.*` duplicates of `l<i>.gcn1.conv.<L-1>.*`; they are
// reported through state_dict_aliases().
#include <torch/torch.h>

#include <string>
#include <vector>

#include "common/skeleton_layout.h"
#include "models/trunk.h"
#include "models/sync_norm.h"

namespace ne::models {

// 1x1 conv (2C -> C', no bias) + BN + LeakyReLU(0.2) on [neighbour - centre, centre] of the k
// nearest joints (feature space), max over neighbours.
struct EdgeConvImpl : torch::nn::Module {
  EdgeConvImpl(int64_t in, int64_t out, int64_t k);
  torch::Tensor forward_nv(const torch::Tensor& x);  // (N, C, V) -> (N, C', V)
  torch::Tensor forward(torch::Tensor x);            // (N, C, T, V) -> mean over T -> (N, C', T, V)
  torch::nn::Sequential conv{nullptr};
  int64_t k;
};
TORCH_MODULE(EdgeConv);

struct AhaImpl : torch::nn::Module {
  AhaImpl(int64_t channels, const std::vector<std::vector<int>>& groups);
  torch::Tensor forward(torch::Tensor x);  // (N, C, L, T, V) -> (N, C, T, V)
  torch::nn::Sequential conv_down{nullptr};
  EdgeConv edge_conv{nullptr};
  torch::nn::Conv1d aggregate{nullptr};
  std::vector<torch::Tensor> layer_joints;  // int64 joint indices of G_i U G_i+1
};
TORCH_MODULE(Aha);

struct HdGconvImpl : GraphConvImpl {
  HdGconvImpl(int64_t in, int64_t out, torch::Tensor A, const std::vector<std::vector<int>>& groups, bool att);
  torch::Tensor forward(torch::Tensor x) override;  // (N', C_in, T, V) -> (N', C_out, T, V)
  torch::Tensor PA;
  torch::nn::ModuleList conv_down, conv;
  Aha aha{nullptr};
  torch::nn::Sequential down{nullptr};
  BatchNorm2d bn{nullptr};
  int64_t num_layers, num_subset, in_channels, out_channels;
};
TORCH_MODULE(HdGconv);

struct HdGcnImpl : TrunkClassifierImpl {
  // com: centre of mass, 1-based (ntu25: 1, 2, 21); 0 = default (21 on ntu25, else the centre).
  HdGcnImpl(const TrunkOptions& o, const SkeletonLayout& layout, int com);
  std::vector<std::pair<std::string, std::string>> state_dict_aliases() const override;
  std::string groups_source;
  int64_t num_layers = 0;
};
TORCH_MODULE(HdGcn);
using HDGCN = HdGcn;

}  // namespace ne::models
