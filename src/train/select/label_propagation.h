#pragma once
// Relabelling by label propagation in a label-free embedding (issue 29; docs/pretrain.md
// "Relabelling by label propagation").
//
// At high symmetric noise a sample's own label is a weak vote (at 80% over 10 classes the true
// class holds 0.2 of the labels against 0.089 per wrong class), and so is a small neighbourhood's.
// Propagation pools the votes of a whole region of the kNN graph: R = (1 - alpha) (I - alpha S)^-1
// (Zhou et al. 2004, "Learning with local and global consistency"), S = D^-1/2 W D^-1/2 with W
// the symmetrised kNN graph of the embedding weighted by the cosine similarity to the power gamma
// (the graph of Iscen et al. 2019). A sample's corrected label is the class with the largest
// share of (R Y)_i - R_ii Y_i, Y the one-hot given labels: leave-one-out, its own label never
// votes for itself (R_ii is the largest entry of its row, so with it the propagation mostly hands
// the given label back: measured on NW-UCLA at 80%, 23% right against 40% without it).
//
// Leave-one-out also gives an honest criterion for the graph's k and alpha: the share of samples
// whose corrected label equals their given one. Under symmetric noise of rate r over C classes it
// is (1 - r) a + r (1 - a) / (C - 1) for a corrected-label accuracy a (the own label is
// independent of its leave-one-out prediction), increasing in a; over the whole training split it
// ranks settings far better than a 10% validation split can (choose_propagation).
//
// R Y and diag(R) exactly from the dense inverse up to dense_limit samples; above, R Y by
// conjugate gradients on the sparse graph and diag(R) by Hutchinson's estimator (64 seeded
// Rademacher probes through the same solver), so it scales with the training split.
#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::train {

struct PropagationOptions {
  int k = 20;            // neighbours per sample in the graph (itself excluded)
  double alpha = 0.9;    // how far votes travel: near 0 the neighbours' vote, near 1 whole regions
  double gamma = 3.0;    // edge weight = max(0, cosine similarity)^gamma
  int max_iter = 500;    // conjugate-gradient iterations at most
  double tol = 1e-8;     // stop when every column's residual norm is below tol x its right side's
  int probes = 64;       // Hutchinson probes for diag(R) above dense_limit samples
  std::uint64_t seed = 1;
  std::int64_t dense_limit = 4096;  // up to this many samples: the dense inverse (N^2 doubles)
};

// emb: (N, D); labels: N given labels in 0..C-1. Returns (N, C) double: each row the
// leave-one-out propagated label shares (sum 1; a sample no other label reaches keeps its own).
// DataError on a label out of range or a non-finite embedding; ConfigError on bad options.
torch::Tensor propagate_labels(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int num_classes,
                               const PropagationOptions& o = {});
// The corrected labels: each row's largest share (ties to the lower class).
std::vector<std::int64_t> propagated_labels(const torch::Tensor& shares);

// The settings tried (every k x alpha) on one or more embeddings of the same samples (the
// modalities: their shares averaged); the chosen one has the largest leave-one-out agreement
// with the given labels (ties to the earlier setting).
struct PropagationChoice {
  PropagationOptions options;
  torch::Tensor shares;                       // (N, C) of the chosen setting
  nlohmann::json tried = nlohmann::json::array();  // [{k, alpha, agreement}] in grid order
};
PropagationChoice choose_propagation(const std::vector<torch::Tensor>& embs, const std::vector<std::int64_t>& labels,
                                     int num_classes, const std::vector<int>& ks, const std::vector<double>& alphas,
                                     PropagationOptions base = {});

}  // namespace ne::train
