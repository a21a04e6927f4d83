#pragma once
// MoCo v2 (He et al. 2020; as SkeletonCLR / AimCLR use it) on any backbone of models/factory:
// a query encoder (the backbone's pooled features, its classifier head unused, then an MLP
// projection head) trained by InfoNCE against a momentum key encoder of the same shape, with a
// FIFO queue of past keys as negatives. Everything that must survive a resume (both encoders,
// both heads, the queue and its pointer) is a parameter or buffer of MocoNet, so state.pt holds it.
#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "models/classifier.h"
#include "models/factory.h"
#include "train/pretrain_config.h"

namespace ne::train {

// feature_dim -> hidden -> ReLU -> out (MoCo v2's MLP head)
struct ProjectionHeadImpl : torch::nn::Module {
  ProjectionHeadImpl(std::int64_t in, std::int64_t hidden, std::int64_t out);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(ProjectionHead);

struct MocoNetImpl : torch::nn::Module {
  // The query encoder is initialised from derive_seed(seed, kNetInit) (as network 0 of a
  // classifier method), the heads and the queue from their own streams; the key encoder and key
  // head start as copies of the query side.
  MocoNetImpl(const models::ModelSpec& spec, const PretrainConfig& p, std::uint64_t seed);
  torch::Tensor embed(const torch::Tensor& x);  // (N, C, T, V, M) -> pooled backbone features (N, F)
  torch::Tensor query(const torch::Tensor& x);  // L2-normalised projections (N, out), with grad
  torch::Tensor key(const torch::Tensor& x);    // L2-normalised key projections (N, out), no grad
  // The query side's trainable parameters: backbone without its classifier head, and the head.
  std::vector<torch::Tensor> query_parameters();
  void momentum_update(double m);    // key side = m * key + (1 - m) * query, parameter by parameter
  void enqueue(const torch::Tensor& keys);

  models::ModelSpec spec;
  models::Classifier encoder_q, encoder_k;
  ProjectionHead head_q{nullptr}, head_k{nullptr};
  torch::Tensor queue;      // (queue, out) float: negatives (empty with in-batch negatives)
  torch::Tensor queue_ptr;  // (1,) long: the next row to overwrite
};
TORCH_MODULE(MocoNet);

// InfoNCE, mean over the batch. q, k: (N, D) L2-normalised; queue (K, D) with K > 0: logits
// [q.k, q.queue^T] / t, the positive first (MoCo); queue empty: in-batch negatives, logits
// q.k^T / t with the positive of row i at column i.
torch::Tensor info_nce(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& queue, double temperature);
// The logits InfoNCE scores (before the temperature) and their targets: [q.k, q.queue] with target 0,
// or with an empty queue q.k' (in-batch negatives) with target i; info_nce is their cross-entropy.
std::pair<torch::Tensor, torch::Tensor> info_nce_logits(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& queue);
// key = key * m + query * (1 - m) for every pair (no grad), exactly that expression.
void momentum_update(const std::vector<torch::Tensor>& key, const std::vector<torch::Tensor>& query, double m);
// Writes keys' rows into the queue from row ptr on, wrapping around at its end (a FIFO: the
// oldest rows are overwritten first); ptr advances by the number of keys, modulo the queue length.
void enqueue(torch::Tensor& queue, torch::Tensor& ptr, const torch::Tensor& keys);

}  // namespace ne::train
