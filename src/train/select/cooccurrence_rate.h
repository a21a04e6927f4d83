#pragma once
// A noise-rate estimate from the label co-occurrence of neighbours in a label-free embedding that
// does not read impure neighbourhoods as noise (issue 29 item 5; docs/pretrain.md "The
// co-occurrence test").
//
// M[a][b]: the share of (sample, neighbour) pairs whose given labels are (a, b), symmetrised.
// Under symmetric noise of rate r, M = T D T with T = alpha I + beta J (beta = r / (C - 1),
// alpha = 1 - rC / (C - 1)) and D the joint of the pairs' true classes, which has no negative
// entry; T^-1 = (I - beta J) / alpha, so
//   X(r)_ab = alpha^2 (T^-1 M T^-1)_ab = M_ab - beta (m_a + m_b) + beta^2      (m: M's row sums)
// is D_ab alpha^2 at the true rate and falls as r passes it. Impure neighbourhoods only make D's
// off-diagonal entries positive; the rate is identified by the class pairs that are (almost) never
// neighbours. The estimate is the largest r such that at every rate up to it no off-diagonal
// entry of X is significantly negative: z_ab = X_ab / sd_ab > -z*, sd_ab the standard deviation of
// X_ab over bootstrap resamples of the samples (each with its neighbours), z* the one-sided 5%
// critical value Bonferroni-corrected over the C (C - 1) / 2 class pairs (3.06 for C = 10). So the
// test's size, not a quantile fitted to known rates, sets the threshold; sampling noise (which
// T^-1 amplifies 1 / alpha^2-fold, ~80x at 80% over 10 classes) widens sd and the test waits for
// evidence, so where the test has little power (high rates, few samples) the estimate errs up, to
// the cap 0.98 (C - 1) / C when nothing is ever significant. Interval: the same rule with each
// bootstrap resample as the point; their 2.5-97.5% spread placed around the point (shifted by the
// point minus their median: a resample's added noise makes the rule stop earlier, so the raw
// range sits below the point). Assumes symmetric noise; under asymmetric (pair) noise it
// underestimates (a flip to one class looks like a confusable pair).
#include <cstdint>
#include <vector>

#include "train/select/noise_rate.h"

namespace ne::train {

struct CooccurrenceOptions {
  int bootstrap = 200;        // resamples for sd and the interval
  double family_alpha = 0.05; // the test's size over all class pairs
  double step = 0.001;        // the grid of rates scanned from 0
};

// counts: N x C row-major, how many of each sample's neighbours carry each label; own: N labels.
// k: the neighbours counted (for the method's text). DataError on a label outside 0..C-1, a
// negative or non-finite count, or fewer than 2 samples.
NoiseRateEstimate estimate_noise_rate_cooccurrence(const std::vector<float>& counts, const std::vector<std::int64_t>& own,
                                                   int num_classes, int k, std::uint64_t seed,
                                                   const CooccurrenceOptions& opt = {});

// z* = the (1 - family_alpha / pairs) quantile of the standard normal (pairs = C (C - 1) / 2).
double bonferroni_z(int num_classes, double family_alpha);

}  // namespace ne::train
