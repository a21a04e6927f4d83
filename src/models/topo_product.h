#pragma once
// CTR-GCN's channel-wise topology product summed over the K subsets, as one autograd op:
//   y[b, t, u] = sum_k sum_v x[b, k, t, v] * a[b, k, u, v]
// x (B, K, T, V), a (B, K, U, V) -> y (B, T, U). On CPU with U <= 32 and K*V <= 96 it runs the
// kernels of topo_kernels.h in parallel over B (forward and backward); elsewhere (CUDA, bigger
// graphs, or NE_TOPO=bmm in the environment) it is K batched matrix products.
#include <torch/torch.h>

#include <string>

namespace ne::models {

torch::Tensor topo_product(const torch::Tensor& x, const torch::Tensor& a);

// The CPU path in use for eligible shapes: "bmm" (NE_TOPO=bmm) or the kernels' build
// ("avx512", "avx2", "plain"; topo::active_isa).
std::string topo_product_path();

// The same product with LibTorch's bmm (the fallback; tests compare the two).
torch::Tensor topo_product_bmm(const torch::Tensor& x, const torch::Tensor& a);

}  // namespace ne::models
