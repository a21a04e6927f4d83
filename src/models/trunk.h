#pragma once
// The 10-unit TCN-GCN trunk shared by CTR-GCN and HD-GCN (and, with two units, the MoE gate):
// data_bn over M*V*C channels, l1..l10 (64, 64, 64, 64, 128/2, 128, 128, 256/2, 256, 256 for
// base width 64), mean over T*V then persons, dropout, fc. State-dict names: data_bn.*,
// l<i>.gcn1.*, l<i>.tcn1.*, l<i>.residual.*, fc.*.
#include <torch/torch.h>

#include <functional>
#include <memory>

#include "models/classifier.h"
#include "models/ctrgc.h"
#include "models/tcn.h"
#include "models/sync_norm.h"

namespace ne::models {

struct TrunkOptions {
  int64_t in_channels = 3;
  int64_t num_classes = 60;
  int64_t num_joints = 25;
  int64_t persons = 2;
  int64_t base_channels = 64;
  double dropout = 0.0;
  bool separate_tcn_bias = false;  // HD-GCN's TemporalConv keeps its bias apart
};

// y = ReLU(MSTCN(GCN(x)) + residual(x)); residual: none, identity, or unit_tcn (1x1, stride s).
struct TcnGcnUnitImpl : torch::nn::Module {
  TcnGcnUnitImpl(std::shared_ptr<GraphConvImpl> gcn, int64_t in, int64_t out, int64_t stride, bool residual,
                 bool separate_tcn_bias);
  torch::Tensor forward(torch::Tensor x);  // (N', C_in, T, V) -> (N', C_out, T/s, V); --recompute aware
  torch::Tensor forward_unit(const torch::Tensor& x);  // the same, always keeping its activations
  std::shared_ptr<GraphConvImpl> gcn1;
  MsTcn tcn1{nullptr};
  UnitTcn residual{nullptr};  // null: identity or none (see has_residual)
  bool has_residual;
};
TORCH_MODULE(TcnGcnUnit);

// gcn(unit index 1..10, in, out) builds the spatial block of a unit.
using GcnMaker = std::function<std::shared_ptr<GraphConvImpl>(int unit, int64_t in, int64_t out)>;

struct TrunkClassifierImpl : ClassifierImpl {
  TrunkClassifierImpl(const TrunkOptions& o, const GcnMaker& gcn);
  torch::Tensor forward(torch::Tensor x) override;           // (N, C, T, V, M) -> (N, K)
  torch::Tensor forward_features(torch::Tensor x) override;  // (N, C, T, V, M) -> (N, 4*base)
  torch::Tensor classify(torch::Tensor features) override;   // (N, 4*base) -> (N, K)
  int64_t feature_dim() const override { return 4 * opt.base_channels; }
  TrunkOptions opt;
  BatchNorm1d data_bn{nullptr};
  std::vector<TcnGcnUnit> layers;
  torch::nn::Dropout drop_out{nullptr};
  torch::nn::Linear fc{nullptr};
};

// (N, C, T, V, M) -> data_bn over M*V*C -> (N*M, C, T, V)
torch::Tensor apply_data_bn(BatchNorm1d& bn, const torch::Tensor& x);

}  // namespace ne::models
