#pragma once
// Noise-rate estimation for users who do not know their noise ratio (`method.forget_rate:
// "auto"`), from the networks' predictions on the training samples; never sees the true labels.
// Two estimators: confident learning (estimate_noise_rate_confident, the one "auto" uses) and a
// loss mixture (estimate_noise_rate, reported beside it).
//
// Loss mixture, as DivideMix does on images (Li et al. 2020): the losses of the given labels are min-max
// normalised and a two-component 1-D Gaussian mixture is fitted by EM; early in training, before
// the networks memorise the wrong labels, the clean samples form the low-loss component and the
// mislabelled ones the high-loss component. The estimate is the high-loss component's weight;
// the interval is the 2.5-97.5% range of the same fit on bootstrap resamples of the losses.
#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::train {

struct LossMixture {
  double mean[2] = {0, 0}, var[2] = {1, 1}, weight[2] = {0.5, 0.5};  // [0] = low-loss component
  int iterations = 0;
  // posterior probability of the high-loss (noisy) component for one normalised loss
  double noisy_posterior(double x) const;
};

// EM on x (any scale), components ordered by mean; reg is added to each variance (sklearn's
// reg_covar, DivideMix's 5e-4 on [0, 1]-normalised losses).
LossMixture fit_two_gaussians(const std::vector<double>& x, int max_iter = 200, double tol = 1e-7, double reg = 5e-4);

struct NoiseRateEstimate {
  double value = 0, low = 0, high = 0;  // estimate and bootstrap interval
  std::int64_t samples = 0;
  std::string method;                   // how it was made
  LossMixture mixture;                  // the loss-mixture fit (normalised losses), when made
  bool has_mixture = false;
  nlohmann::json to_json() const;       // {"value", "low", "high", "samples", "method"[, "mixture"]}
};

// losses: per-sample CE of the given (possibly noisy) labels. bootstrap: resamples for the interval.
NoiseRateEstimate estimate_noise_rate(const std::vector<double>& losses, std::uint64_t seed, int bootstrap = 200);

// Confident learning (Northcutt et al. 2021; cleanlab's compute_confident_joint): per class j the
// threshold t_j = mean predicted probability of j over the samples labelled j; a sample's
// confident class is its most probable class among those with p_k >= t_k (-1: none).
struct ConfidentJoint {
  std::vector<double> thresholds;         // per class
  std::vector<std::int64_t> confident;    // per row: confident class or -1
};
ConfidentJoint confident_joint(const std::vector<float>& probs, const std::vector<std::int64_t>& given, int num_classes);

// The noise rate of the calibrated confident joint (cleanlab's estimate_joint: each given-label
// row rescaled to that label's count): sum over labels i of n_i * off_i / c_i, over N, where c_i
// samples labelled i have a confident class and off_i of them a different one. Interval:
// bootstrap over samples. probs: N x K row-major class probabilities (out-of-sample or before
// memorisation), given: the labels to judge.
NoiseRateEstimate estimate_noise_rate_confident(const std::vector<float>& probs, const std::vector<std::int64_t>& given,
                                                int num_classes, std::uint64_t seed, int bootstrap = 200);

// The q quantile of v (0 <= q <= 1), linear between order statistics.
double quantile(std::vector<double> v, double q);

// The 2.5-97.5% range of stat(rows) over `bootstrap` resamples of n rows drawn with replacement
// (one seeded stream: the interval is a function of the seed); {value, value} without resamples.
std::pair<double, double> bootstrap_interval(std::size_t n, std::uint64_t seed, int bootstrap, double value,
                                             const std::function<double(const std::vector<std::size_t>&)>& stat);

}  // namespace ne::train
