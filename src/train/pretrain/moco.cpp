#include <torch/torch.h>

#include "train/pretrain/moco.h"

#include <algorithm>

#include "common/error.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "models/encoder_io.h"

namespace ne::train {

namespace F = torch::nn::functional;

ProjectionHeadImpl::ProjectionHeadImpl(std::int64_t in, std::int64_t hidden, std::int64_t out)
    : fc1(register_module("fc1", torch::nn::Linear(in, hidden))), fc2(register_module("fc2", torch::nn::Linear(hidden, out))) {}

torch::Tensor ProjectionHeadImpl::forward(const torch::Tensor& x) { return fc2(torch::relu(fc1(x))); }

MocoNetImpl::MocoNetImpl(const models::ModelSpec& s, const PretrainConfig& p, std::uint64_t seed) : spec(s) {
  torch::manual_seed(derive_seed(seed, seed_stream::kNetInit));
  encoder_q = register_module("encoder_q", models::make_classifier(spec));
  torch::manual_seed(derive_seed(seed, seed_stream::kPretrainHead));
  head_q = register_module("head_q", ProjectionHead(encoder_q->feature_dim(), p.proj_hidden, p.proj_out));
  encoder_k = register_module("encoder_k", models::make_classifier(spec));
  head_k = register_module("head_k", ProjectionHead(encoder_q->feature_dim(), p.proj_hidden, p.proj_out));
  {
    torch::NoGradGuard ng;
    auto copy = [](torch::nn::Module& dst, const torch::nn::Module& src) {
      auto sp = src.named_parameters(true), sb = src.named_buffers(true);
      for (auto& d : dst.named_parameters(true)) d.value().copy_(sp[d.key()]), d.value().set_requires_grad(false);
      for (auto& d : dst.named_buffers(true)) d.value().copy_(sb[d.key()]);
    };
    copy(*encoder_k, *encoder_q);
    copy(*head_k, *head_q);
  }
  torch::manual_seed(derive_seed(seed, seed_stream::kPretrainQueue));
  queue = register_buffer("queue", F::normalize(torch::randn({p.queue, p.proj_out}), F::NormalizeFuncOptions().dim(1)));
  queue_ptr = register_buffer("queue_ptr", torch::zeros({1}, torch::kLong));
}

torch::Tensor MocoNetImpl::embed(const torch::Tensor& x) { return encoder_q->forward_features(x); }

torch::Tensor MocoNetImpl::query(const torch::Tensor& x) {
  return F::normalize(head_q(encoder_q->forward_features(x)), F::NormalizeFuncOptions().dim(1));
}

torch::Tensor MocoNetImpl::key(const torch::Tensor& x) {
  torch::NoGradGuard ng;
  return F::normalize(head_k(encoder_k->forward_features(x)), F::NormalizeFuncOptions().dim(1));
}

std::vector<torch::Tensor> MocoNetImpl::query_parameters() {
  std::vector<torch::Tensor> out;
  for (auto& p : encoder_q->named_parameters(true))
    if (!models::is_head_key(spec.backbone, p.key())) out.push_back(p.value());
  for (auto& p : head_q->parameters()) out.push_back(p);
  return out;
}

void MocoNetImpl::momentum_update(double m) {
  std::vector<torch::Tensor> key, query;
  auto add = [&](torch::nn::Module& k, torch::nn::Module& q) {
    auto qp = q.named_parameters(true);
    for (auto& p : k.named_parameters(true)) key.push_back(p.value()), query.push_back(qp[p.key()]);
  };
  add(*encoder_k, *encoder_q);
  add(*head_k, *head_q);
  train::momentum_update(key, query, m);
}

void MocoNetImpl::enqueue(const torch::Tensor& keys) { train::enqueue(queue, queue_ptr, keys); }

std::pair<torch::Tensor, torch::Tensor> info_nce_logits(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& queue) {
  NE_CHECK(q.dim() == 2 && q.sizes() == k.sizes(), Error, "info_nce: queries {} and keys {} must both be (N, D)",
           c10::str(q.sizes()), c10::str(k.sizes()));
  const auto N = q.size(0);
  const auto opt = torch::TensorOptions().dtype(torch::kLong).device(q.device());
  if (queue.defined() && queue.size(0) > 0)
    return {torch::cat({(q * k).sum(1, true), q.matmul(queue.t())}, 1), torch::zeros({N}, opt)};
  return {q.matmul(k.t()), torch::arange(N, opt)};
}

torch::Tensor info_nce(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& queue, double temperature) {
  const auto [logits, target] = info_nce_logits(q, k, queue);
  return F::cross_entropy(logits / temperature, target);
}

void momentum_update(const std::vector<torch::Tensor>& key, const std::vector<torch::Tensor>& query, double m) {
  NE_CHECK(key.size() == query.size(), Error, "momentum_update: {} key and {} query tensors", key.size(), query.size());
  torch::NoGradGuard ng;
  for (std::size_t i = 0; i < key.size(); ++i) key[i].copy_(key[i] * m + query[i] * (1.0 - m));
}

void enqueue(torch::Tensor& queue, torch::Tensor& ptr, const torch::Tensor& keys) {
  const auto K = queue.size(0);
  if (K == 0) return;
  torch::NoGradGuard ng;
  // one copy: the last min(n, K) keys into slots p, p + 1, ... (mod K); with n > K the earlier keys
  // would be overwritten within the same call anyway
  const auto n = keys.size(0), m = std::min(n, K);
  const std::int64_t p = ptr.item<std::int64_t>(), start = (p + n - m) % K;
  queue.index_copy_(0, (torch::arange(m, torch::kLong) + start).remainder(K).to(queue.device()), keys.narrow(0, n - m, m));
  ptr.fill_((p + n) % K);
}

}  // namespace ne::train
