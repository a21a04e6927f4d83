#pragma once
// Cleaning in a label-free embedding (docs: algorithms.md section 10.4): each training sample's
// kNN label agreement, and a noise-rate estimate from the neighbours' labels.
//
// In an embedding learned without labels (pretrain), a sample's neighbours carry labels whose
// noise is independent of the sample's own: in a neighbourhood of its true class a clean sample's
// label is shared by about (1 - r) of its neighbours, a mislabelled one's by about r / (C - 1).
//
// The noise-rate estimate treats the k neighbours' labels as annotators of the sample's latent
// true class and fits the Dawid-Skene model (Dawid & Skene 1979) by EM: class priors, one shared
// C x C transition matrix T[true][observed] for every label (a neighbour's and the sample's own),
// and per sample the posterior of its true class given the k + 1 labels seen at it. The estimate
// is the mean posterior probability that a sample's own label is not its true class. Why this
// one: simulated on pure neighbourhoods (C = 10, 60 per class, k = 20) it gives 0.200 / 0.500 /
// 0.811 at realised rates 0.2 / 0.5 / 0.8 and 0.400 at asymmetric 0.4, where confident learning
// on the kNN-smoothed label shares (select/noise_rate.h, with its per-class thresholds) gave
// 0.20 / 0.50 / 0.86-0.88: at 80% the true class holds only 0.2 of a neighbourhood against 0.089
// per wrong class, so k = 20 neighbours often rank a wrong class first, and the hard assignment
// counts those clean samples as noisy, while the EM weighs every label at once (soft). Both
// overestimate where neighbourhoods are impure (a neighbour of another class looks like noise):
// with 20% impure neighbours the EM gave 0.84 at 0.8. A clean sample whose neighbourhood is
// mostly another class cannot be told from a mislabelled one, so on a weak embedding the estimate
// is biased up by about (1 - r) x the kNN error: the built-in synthetic set (540 training
// sequences, 12 classes) with a 12-epoch width-8 encoder (kNN test top-1 0.728 on true labels)
// gave 0.464 / 0.667 / 0.829 at symmetric 0.2 / 0.5 / 0.8 and 0.579 at asymmetric 0.4 (docs/pretrain.md).
// Interval: the 2.5-97.5% range of the same fit on bootstrap resamples of the samples (their
// neighbourhoods fixed).
#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <vector>

#include "train/select/noise_rate.h"

namespace ne::train {

// emb: (N, D) embedding, labels: N given labels. Per sample: the share of its k nearest
// neighbours by cosine similarity (itself excluded) whose given label is its own.
std::vector<float> knn_label_agreement(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int k);
// N x num_classes row-major: per sample the share of its k nearest neighbours (itself excluded)
// carrying each label.
std::vector<float> knn_label_distribution(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int k,
                                          int num_classes);
// The noise rate of `labels` from the embedding (see above); value, low, high.
// (N, C) float: how many of each sample's k nearest neighbours (cosine, itself excluded) carry each
// label; the one kNN search the functions below need (DataError on a label outside 0..C-1).
torch::Tensor knn_label_counts(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int k, int num_classes);
// The estimate below from those counts (k: the neighbours counted, for the method's text).
NoiseRateEstimate estimate_noise_rate_counts(const torch::Tensor& counts, const std::vector<std::int64_t>& labels, int k,
                                             std::uint64_t seed, int bootstrap = 200);
NoiseRateEstimate estimate_noise_rate_knn(const torch::Tensor& emb, const std::vector<std::int64_t>& labels,
                                          int num_classes, int k, std::uint64_t seed, int bootstrap = 200);
// Per sample, the fitted model's posterior probability that its own label is its true class (a
// selection score beside the agreement: it weighs every neighbour's label by the fitted noise).
std::vector<float> knn_clean_posterior(const torch::Tensor& emb, const std::vector<std::int64_t>& labels,
                                       int num_classes, int k);
// The Dawid-Skene fit itself. counts: (N, C) how many of each sample's neighbours carry each label;
// own: (N,) long, its own label. Returns (N,) double: the posterior probability that the own label
// is the true class; the noise-rate estimate is 1 - its mean.
torch::Tensor dawid_skene_clean_posterior(const torch::Tensor& counts, const torch::Tensor& own, int max_iter = 100);
// The deconvolution estimate (symmetric noise): with T the C x C noise matrix of rate r, the
// co-occurrence M of (own label, neighbour label) over every (sample, neighbour) pair is
// T' D T, D the joint of their true classes, which has no negative entry; T^-1 M T^-1 loses that
// as r passes the truth. If some class pairs are (almost) never neighbours (D's smallest
// off-diagonal entries near 0), the rate is the largest r at which the `quantile` quantile of the
// off-diagonal entries of T^-1 M T^-1 (the median by default) is still >= 0. Unlike the Dawid-Skene fit it does
// not take neighbours for the sample's class: impure neighbourhoods stay in D.
double deconvolution_noise_rate(const torch::Tensor& counts, const torch::Tensor& own, double quantile = 0.5);
// P(a correctly labelled sample's v > a mislabelled one's), ties counting half (an AUC): how well
// a per-sample score separates them against the true labels (0.5: not at all).
double separation_auc(const std::vector<float>& v, const std::vector<std::int64_t>& given,
                      const std::vector<std::int64_t>& truth);
// knn_agreement.npy: (N,) float32, row i = split position i (written atomically).
void write_knn_agreement(const std::filesystem::path& path, const std::vector<float>& agreement);

}  // namespace ne::train
