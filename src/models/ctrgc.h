#pragma once
// CTR-GCN's spatial block: three CTRGC sub-blocks (channel-wise topology refinement), one per
// subset of A, with a learnable PA (3, V, V), a shared scalar alpha (init 0), BN (gamma 1e-6)
// and the `down` residual. State-dict names: PA, alpha, convs.<k>.conv{1..4}.*, down.{0,1}.*, bn.*.
#include <torch/torch.h>
#include "models/sync_norm.h"

namespace ne::models {

// A spatial graph convolution (N', C_in, T, V) -> (N', C_out, T, V), the part that differs
// between CTR-GCN and HD-GCN units.
struct GraphConvImpl : torch::nn::Module {
  virtual torch::Tensor forward(torch::Tensor x) = 0;
};

struct CtrgcImpl : torch::nn::Module {
  CtrgcImpl(int64_t in, int64_t out);
  // Reference form: (N', C_in, T, V), A (V, V) -> (N', C_out, T, V)
  torch::Tensor forward(torch::Tensor x, torch::Tensor A, torch::Tensor alpha);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, conv3{nullptr}, conv4{nullptr};
  int64_t in_channels, out_channels, rel_channels;
};
TORCH_MODULE(Ctrgc);

struct UnitGcnImpl : GraphConvImpl {
  // A: (K, V, V) initial adjacency. residual=false drops the `down` branch entirely.
  UnitGcnImpl(int64_t in, int64_t out, torch::Tensor A, bool residual = true);
  // (N', C_in, T, V) -> (N', C_out, T, V); fused form: the channel means are taken before
  // conv1/conv2 (they are linear), the three conv3 run as one conv and the topology products
  // accumulate into one buffer.
  torch::Tensor forward(torch::Tensor x) override;
  // The Python evaluation order (three CTRGC forwards and an einsum each), for tests.
  torch::Tensor forward_reference(torch::Tensor x);
  torch::Tensor PA, alpha;
  torch::nn::ModuleList convs;
  torch::nn::Sequential down{nullptr};  // null when in == out (identity) or residual == false
  BatchNorm2d bn{nullptr};
  int64_t in_channels, out_channels, num_subset;
  bool residual;

 private:
  torch::Tensor down_forward(const torch::Tensor& x);
};
TORCH_MODULE(UnitGcn);

}  // namespace ne::models
