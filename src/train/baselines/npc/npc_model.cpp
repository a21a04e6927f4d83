#include <torch/torch.h>

#include "train/baselines/npc/npc_model.h"

#include "common/error.h"

namespace ne::train {

namespace F = torch::nn::functional;

std::pair<torch::Tensor, torch::Tensor> knn_representatives(const torch::Tensor& probs, const torch::Tensor& yhat) {
  const auto K = probs.size(1);
  // probability of each sample's own predicted class; -1 where the sample is not predicted c
  auto own = probs.gather(1, yhat.view({-1, 1})).squeeze(1);
  std::vector<std::int64_t> rows, classes;
  auto mask_all = F::one_hot(yhat, K).to(torch::kBool);  // (B, K)
  auto score = torch::where(mask_all, own.unsqueeze(1).expand_as(probs), torch::full_like(probs, -1.0));
  auto [best, arg] = score.max(0);  // per class: the most confident sample predicted c
  auto present = mask_all.any(0);
  for (std::int64_t c = 0; c < K; ++c)
    if (present[c].item<bool>()) rows.push_back(arg[c].item<std::int64_t>()), classes.push_back(c);
  return {torch::tensor(rows, torch::kLong), torch::tensor(classes, torch::kLong)};
}

torch::Tensor knn_predict_proba(const torch::Tensor& ref, const torch::Tensor& ref_labels, const torch::Tensor& query,
                                int num_classes, int k) {
  NE_CHECK(ref.size(0) > 0, DataError, "npc: the KNN prior has no representatives");
  const auto kk = std::min<std::int64_t>(k, ref.size(0));
  auto d = torch::cdist(query.to(torch::kFloat64), ref.to(torch::kFloat64));  // (Q, R)
  auto [dist, idx] = d.topk(kk, 1, /*largest=*/false);
  auto zero = dist.eq(0);
  auto has_zero = zero.any(1, /*keepdim=*/true);
  auto w = torch::where(has_zero, zero.to(torch::kFloat64), 1.0 / dist.clamp_min(1e-300));
  auto lab = ref_labels.index({idx});  // (Q, kk)
  auto proba = torch::zeros({query.size(0), num_classes}, torch::kFloat64).scatter_add_(1, lab, w);
  return (proba / proba.sum(1, true)).to(torch::kFloat);
}

torch::Tensor npc_alpha_prior(const torch::Tensor& knn_class, int K, double rho) {
  return F::one_hot(knn_class, K).to(torch::kFloat) * rho + 1.0 + 1.0 / K;
}

NpcModelImpl::NpcModelImpl(models::Classifier f, int num_classes) : fe(std::move(f)), K(num_classes) {
  register_module("fe", fe);
  encoder = register_module("encoder", torch::nn::Linear(2 * K, K));
  decoder = register_module("decoder", torch::nn::Linear(2 * K, K));
}

torch::Tensor NpcModelImpl::alpha(const torch::Tensor& fe_logits, const torch::Tensor& yhat_onehot) {
  return F::softplus(encoder(torch::cat({fe_logits, yhat_onehot}, 1))) + 1.0 + 1.0 / K;
}

torch::Tensor NpcModelImpl::decode(const torch::Tensor& fe_logits, const torch::Tensor& z) {
  return decoder(torch::cat({fe_logits, z}, 1));
}

std::pair<torch::Tensor, torch::Tensor> NpcModelImpl::forward(const torch::Tensor& x, const torch::Tensor& yhat_onehot) {
  auto logits = fe->forward(x);
  auto a = alpha(logits, yhat_onehot);
  return {decode(logits, npc_latent_sample(a)), a};
}

torch::Tensor npc_latent_sample(const torch::Tensor& alpha) {
  auto eps = torch::rand_like(alpha).clamp_min(1e-12);
  return torch::exp((torch::log(eps * alpha) + torch::lgamma(alpha)) / alpha);
}

NpcLoss npc_loss(const torch::Tensor& recon_logits, const torch::Tensor& yhat_onehot, const torch::Tensor& alpha_prior,
                 const torch::Tensor& alpha, double beta) {
  NpcLoss l;
  l.recon = F::binary_cross_entropy_with_logits(
      recon_logits, yhat_onehot, F::BinaryCrossEntropyWithLogitsFuncOptions().reduction(torch::kSum));
  l.kl = (torch::lgamma(alpha_prior) - torch::lgamma(alpha) + (alpha - alpha_prior) * torch::digamma(alpha)).sum();
  l.total = l.recon + beta * l.kl;
  return l;
}

torch::Tensor npc_calibrated_posterior(const torch::Tensor& alpha_all, const torch::Tensor& p_yhat) {
  auto mode = alpha_all - 1.0;
  mode = mode / mode.sum(2, true);                         // p(y | yhat = j, x): (B, K, K)
  return (mode * p_yhat.unsqueeze(2)).sum(1);              // sum over j
}

torch::Tensor npc_all_alphas(NpcModelImpl& m, const torch::Tensor& fe_logits) {
  const auto B = fe_logits.size(0), K = fe_logits.size(1);
  auto eye = torch::eye(K, fe_logits.options());
  auto lg = fe_logits.unsqueeze(1).expand({B, K, K}).reshape({B * K, K});
  auto oh = eye.unsqueeze(0).expand({B, K, K}).reshape({B * K, K});
  return m.alpha(lg, oh).view({B, K, K});
}

void reset_last_layer(models::ClassifierImpl& net) {
  for (auto& c : net.named_children()) {
    if (c.key() == "fc") {
      if (auto* lin = c.value()->as<torch::nn::Linear>()) return lin->reset_parameters();
    }
    if (c.key() == "fcn") {
      if (auto* conv = c.value()->as<torch::nn::Conv2d>()) return conv->reset_parameters();
    }
  }
  throw ConfigError("npc: the classifier has no last layer named fc (Linear) or fcn (Conv2d) to re-initialise");
}

}  // namespace ne::train
