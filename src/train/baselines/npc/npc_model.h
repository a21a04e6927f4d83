#pragma once
// NPC — Noisy Prediction Calibration (Bae et al., ICML 2022; BaeHeeSun/NPC), the pieces that
// are pure tensor maths: the KNN prior, the generative model (feature extractor + Dirichlet
// encoder + decoder), its loss, and the calibrated posterior. Spec: shared/docs/algorithms.md §5.
#include <torch/torch.h>

#include "models/classifier.h"

namespace ne::train {

// ---- KNN prior (generate_prior.py) ----
// One representative per predicted class in a batch: among the samples predicted c, the one
// with the highest softmax probability for c. Returns (rows into the batch, their classes).
std::pair<torch::Tensor, torch::Tensor> knn_representatives(const torch::Tensor& probs, const torch::Tensor& yhat);

// Distance-weighted k-NN (Euclidean, weights 1/d; a query at distance 0 from some points takes
// only those, as scikit-learn does). Class probabilities (Q, K) for the queries.
torch::Tensor knn_predict_proba(const torch::Tensor& ref, const torch::Tensor& ref_labels, const torch::Tensor& query,
                                int num_classes, int k = 10);

// The Dirichlet prior: 1 + 1/K everywhere, plus rho on the KNN class.
torch::Tensor npc_alpha_prior(const torch::Tensor& knn_class, int num_classes, double rho);

// ---- generative model (library/network.py CVAE) ----
struct NpcModelImpl : torch::nn::Module {
  // fe: a copy of the classifier, its last layer re-initialised (the caller does that).
  NpcModelImpl(models::Classifier fe, int num_classes);
  // Dirichlet concentration from [FE logits, onehot(yhat)]: softplus + 1 + 1/K.
  torch::Tensor alpha(const torch::Tensor& fe_logits, const torch::Tensor& yhat_onehot);
  torch::Tensor decode(const torch::Tensor& fe_logits, const torch::Tensor& z);
  // Training forward: (decoder logits reconstructing yhat, alpha).
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x, const torch::Tensor& yhat_onehot);

  models::Classifier fe;
  torch::nn::Linear encoder{nullptr}, decoder{nullptr};
  int K;
};
TORCH_MODULE(NpcModel);

// The reference's approximate reparameterised Dirichlet sample: z = exp((log(eps*alpha) +
// lgamma(alpha)) / alpha), eps ~ U(0,1); deliberately not renormalised onto the simplex.
torch::Tensor npc_latent_sample(const torch::Tensor& alpha);

// BCE-with-logits (summed) + beta * the reference's simplified Dirichlet KL (summed over the
// batch): sum_k lgamma(a0_k) - lgamma(a_k) + (a_k - a0_k) digamma(a_k).
struct NpcLoss {
  torch::Tensor recon, kl, total;
};
NpcLoss npc_loss(const torch::Tensor& recon_logits, const torch::Tensor& yhat_onehot, const torch::Tensor& alpha_prior,
                 const torch::Tensor& alpha, double beta);

// ---- calibrated prediction (evaluate.py) ----
// alpha_all: (B, K_yhat, K_y) encoder concentrations for every candidate yhat = j; p_yhat: (B, K)
// classifier softmax. Returns p(y|x) = sum_j p(y | yhat=j, x) p(yhat=j | x), with p(y | yhat, x)
// the Dirichlet mode (alpha - 1) normalised over y.
torch::Tensor npc_calibrated_posterior(const torch::Tensor& alpha_all, const torch::Tensor& p_yhat);
// All K encoder passes per sample as one batched op: (B, K) FE logits -> (B, K, K) alphas.
torch::Tensor npc_all_alphas(NpcModelImpl& m, const torch::Tensor& fe_logits);

// Re-initialises the classifier's last layer (Linear `fc` or ST-GCN's 1x1 Conv2d `fcn`) with
// PyTorch's default initialisation. Throws ConfigError when the network has neither.
void reset_last_layer(models::ClassifierImpl& net);

}  // namespace ne::train
