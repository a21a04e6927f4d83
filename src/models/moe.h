#pragma once
// CM-MoE (NoiseEraSAR final/model/ctrgcn.py `Gate`, `Model_moe`): experts (the joint, bone and
// motion classifiers; any one or more named streams) fused by a gate that sees their inputs
// concatenated (9 channels for three 3-D streams).
#include <torch/torch.h>

#include <string>
#include <vector>

#include "common/skeleton_layout.h"
#include "models/classifier.h"
#include "models/kinds.h"
#include "models/sync_norm.h"

namespace ne::models {

struct GateOptions {
  int64_t in_channels = 9;  // joint | bone | motion, 3 channels each
  int64_t num_joints = 25;
  int64_t persons = 2;
  int64_t base_channels = 64;  // units 9 -> base, base -> 2*base (stride 2)
  int64_t num_experts = 3;
  double dropout = 0.1;
};

// data_bn (M*9*V) -> TCN-GCN unit 9->64 (no unit residual) -> unit 64->128 stride 2 -> mean over
// T*V and persons -> dropout -> linear -> softmax. NTU-25/M 2: 93,247 parameters.
// State-dict names: data_bn.*, l1.*, l2.*, fc.* (same unit layout as CTR-GCN).
struct GateImpl : torch::nn::Module {
  GateImpl(const GateOptions& o, const SkeletonLayout& layout);
  torch::Tensor forward(torch::Tensor x);  // (N, 9, T, V, M) -> weights (N, E), rows sum to 1
  GateOptions opt;
  BatchNorm1d data_bn{nullptr};
  std::shared_ptr<torch::nn::Module> l1, l2;
  torch::nn::Dropout drop_out{nullptr};
  torch::nn::Linear fc{nullptr};
};
TORCH_MODULE(Gate);


struct MoeOutput {
  torch::Tensor logits;   // (N, K); with fuse=probs: log of the mixture probabilities
  torch::Tensor weights;  // (N, E) gate weights, one per expert
};

struct MoEImpl : torch::nn::Module {
  // experts[k] is named names[k] ("joint", "bone", "motion": its parameters are expert_<name>.*);
  // the gate has one output per expert. fuse=logits: sum_k w_k * logits_k (the reference code);
  // fuse=probs: log(sum_k w_k softmax_k) (the paper's Eq. 2), so cross-entropy on `logits` is the
  // mixture's NLL either way.
  MoEImpl(std::vector<Classifier> experts, std::vector<std::string> names, Gate gate, MoeFuse fuse = MoeFuse::logits);
  // xs[k]: expert k's input, (N, C, T, V, M)
  MoeOutput forward(const std::vector<torch::Tensor>& xs);
  // forward()'s pieces, for callers that run them on different threads (the same operations):
  // the gate's weights, expert k's logits (without autograd when frozen), and their fusion.
  torch::Tensor gate_weights(const std::vector<torch::Tensor>& xs);
  torch::Tensor expert_logits(int k, const torch::Tensor& x);
  MoeOutput fuse_outputs(const std::vector<torch::Tensor>& logits, const torch::Tensor& w) const;
  // Frozen (the default): experts in eval mode with requires_grad false, kept in eval by train().
  // Unfrozen: experts train with the gate (what the reference code does).
  void set_experts_frozen(bool frozen);
  bool experts_frozen() const { return frozen_; }
  void train(bool on = true) override;
  std::vector<Classifier> experts;
  std::vector<std::string> names;  // per expert
  Gate gate{nullptr};
  MoeFuse fuse;

 private:
  bool frozen_ = true;
};
TORCH_MODULE(MoE);

}  // namespace ne::models
