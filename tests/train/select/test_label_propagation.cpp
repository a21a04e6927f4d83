// Leave-one-out label propagation in an embedding (select/label_propagation.h): the shares equal
// the dense closed form, the sparse path (conjugate gradients, Hutchinson's diagonal) approximates
// it; a sample's own label does not move its row; on tight clusters with 80% symmetric noise (the
// true class 0.2 of a cluster's labels against 0.089 per wrong class) pooling a cluster's votes recovers the true labels where the sample's
// own label and a 5-neighbour vote do not; the chosen setting maximises the leave-one-out
// agreement; bad input is refused.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <random>

#include "common/error.h"
#include "train/select/knn.h"
#include "train/select/label_propagation.h"

using namespace ne::train;

namespace {
struct Clusters {
  torch::Tensor emb;
  std::vector<std::int64_t> truth, noisy;
};
// C clusters of n points around random unit centres (spread sd), labels flipped with probability
// r to another class uniformly (exactly round(r N) flips, as noise --variant exact does).
Clusters clusters(int C, int n, double sd, double r, unsigned seed) {
  torch::manual_seed(seed);
  auto centres = torch::nn::functional::normalize(torch::randn({C, 32}, torch::kDouble),
                                                  torch::nn::functional::NormalizeFuncOptions().dim(1));
  Clusters out;
  std::vector<torch::Tensor> rows;
  for (int c = 0; c < C; ++c) {
    rows.push_back(centres[c].unsqueeze(0) + sd * torch::randn({n, 32}, torch::kDouble));
    for (int i = 0; i < n; ++i) out.truth.push_back(c);
  }
  out.emb = torch::cat(rows).to(torch::kFloat);
  out.noisy = out.truth;
  std::mt19937 g(seed);
  std::vector<std::size_t> order(out.truth.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), g);
  std::uniform_int_distribution<int> other(1, C - 1);
  const auto flips = static_cast<std::size_t>(r * order.size() + 0.5);
  for (std::size_t j = 0; j < flips; ++j) out.noisy[order[j]] = (out.truth[order[j]] + other(g)) % C;
  return out;
}
double accuracy(const std::vector<std::int64_t>& a, const std::vector<std::int64_t>& b) {
  std::size_t same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) same += a[i] == b[i];
  return double(same) / a.size();
}
}  // namespace

namespace {
// The leave-one-out shares computed here from scratch, dense: W = A + A^T with A[i][j] =
// max(0, cos)^gamma for j among i's k nearest, S = D^-1/2 W D^-1/2, R = (I - alpha S)^-1,
// F = R Y with R's diagonal left out, rows normalised.
torch::Tensor dense_loo(const Clusters& cl, int C, const PropagationOptions& o) {
  const auto nn = cosine_knn(cl.emb, cl.emb, o.k, true);
  const auto N = cl.emb.size(0);
  auto W = torch::zeros({N, N}, torch::kDouble);
  for (std::int64_t i = 0; i < N; ++i)
    for (int j = 0; j < o.k; ++j)
      W[i][nn.index[i][j].item<std::int64_t>()] += std::pow(std::max(0.0, nn.similarity[i][j].item<double>()), o.gamma);
  W = W + W.t();
  const auto d = W.sum(1).rsqrt();
  const auto S = d.unsqueeze(1) * W * d.unsqueeze(0);
  auto R = torch::inverse(torch::eye(N, torch::kDouble) - o.alpha * S);
  R.fill_diagonal_(0);
  auto F = R.matmul(torch::one_hot(torch::tensor(cl.noisy, torch::kLong), C).to(torch::kDouble));
  return F / F.sum(1, true);
}
}  // namespace

TEST_CASE("label propagation: the leave-one-out shares equal the dense closed form, and the sparse path approximates it",
          "[unit][pretrain]") {
  const auto cl = clusters(4, 15, 0.5, 0.4, 3);
  PropagationOptions o;
  o.k = 6;
  o.alpha = 0.9;
  o.gamma = 2;
  const auto want = dense_loo(cl, 4, o);
  const auto f = propagate_labels(cl.emb, cl.noisy, 4, o);
  REQUIRE(f.sizes() == want.sizes());
  CHECK((f - want).abs().max().item<double>() < 1e-9);
  CHECK((f.sum(1) - 1).abs().max().item<double>() < 1e-12);
  // above dense_limit: R Y by conjugate gradients, diag(R) by Hutchinson's probes
  o.dense_limit = 10;
  o.probes = 4096;
  const auto sparse = propagate_labels(cl.emb, cl.noisy, 4, o);
  INFO("largest difference " << (sparse - want).abs().max().item<double>());
  CHECK((sparse - want).abs().max().item<double>() < 0.03);
  // the same corrected labels but for near-ties
  CHECK(accuracy(propagated_labels(sparse), propagated_labels(want)) >= 0.95);
}

TEST_CASE("label propagation: a sample's own label never votes for its own corrected label", "[unit][pretrain]") {
  auto cl = clusters(3, 12, 0.3, 0.5, 5);
  PropagationOptions o;
  o.k = 5;
  const auto before = propagate_labels(cl.emb, cl.noisy, 3, o);
  cl.noisy[7] = (cl.noisy[7] + 1) % 3;
  const auto after = propagate_labels(cl.emb, cl.noisy, 3, o);
  CHECK((after[7] - before[7]).abs().max().item<double>() < 1e-12);  // row 7 unchanged
  CHECK((after - before).abs().max().item<double>() > 1e-3);           // the others' rows moved
}

TEST_CASE("label propagation: at 80% symmetric noise on tight clusters the pooled votes recover the true labels",
          "[unit][pretrain]") {
  const auto cl = clusters(10, 100, 0.08, 0.8, 11);
  REQUIRE(accuracy(cl.noisy, cl.truth) == Approx(0.2).margin(1e-9));
  // the pipeline's default grid: k 10 / 20 / 50 x alpha 0.5 / 0.9 / 0.99, chosen by the leave-one-out agreement
  const auto c = choose_propagation({cl.emb}, cl.noisy, 10, {10, 20, 50}, {0.5, 0.9, 0.99});
  const double lp = accuracy(propagated_labels(c.shares), cl.truth);
  // the most local setting, for comparison: one-hop votes of 10 neighbours
  PropagationOptions local;
  local.k = 10;
  local.alpha = 0.5;
  const double lp_local = accuracy(propagated_labels(propagate_labels(cl.emb, cl.noisy, 10, local)), cl.truth);
  // a 5-neighbour weighted vote, for comparison: about 1 true label against 0.45 per wrong class
  const auto vote = knn_vote(cosine_knn(cl.emb, cl.emb, 5, true), cl.noisy, 10);
  const double knn5 = accuracy(std::vector<std::int64_t>(vote.data_ptr<std::int64_t>(), vote.data_ptr<std::int64_t>() + vote.numel()),
                               cl.truth);
  INFO(c.tried.dump());
  INFO("propagation " << lp << " (k " << c.options.k << ", alpha " << c.options.alpha << "), k 10 alpha 0.5 " << lp_local
                        << ", 5-NN vote " << knn5);
  // a cluster of 100 holds about 20 true labels against 8.9 +- 2.8 per wrong class, so even its
  // exact plurality misses a few clusters' classes: 0.85, not 1
  CHECK(lp >= 0.85);
  CHECK(lp > lp_local + 0.2);  // and the criterion found that pooling more is better here
  CHECK(knn5 < 0.6);
}

TEST_CASE("label propagation: the setting chosen has the largest leave-one-out agreement with the given labels",
          "[unit][pretrain]") {
  const auto cl = clusters(5, 30, 0.25, 0.5, 13);
  const std::vector<int> ks = {3, 10};
  const std::vector<double> alphas = {0.5, 0.99};
  const auto c = choose_propagation({cl.emb}, cl.noisy, 5, ks, alphas);
  REQUIRE(c.tried.size() == 4);
  double best = -1;
  for (const auto& t : c.tried) {
    const double a = t["agreement"];
    CHECK(a >= 0.0);
    CHECK(a <= 1.0);
    best = std::max(best, a);
  }
  CHECK(accuracy(propagated_labels(c.shares), cl.noisy) == Approx(best));
  PropagationOptions o;
  o.k = c.options.k;
  o.alpha = c.options.alpha;
  CHECK((c.shares - propagate_labels(cl.emb, cl.noisy, 5, o)).abs().max().item<double>() < 1e-12);
  // two copies of one embedding average to the same shares
  const auto twice = choose_propagation({cl.emb, cl.emb}, cl.noisy, 5, ks, alphas);
  CHECK((twice.shares - c.shares).abs().max().item<double>() < 1e-12);
  CHECK_THROWS_AS(choose_propagation({}, cl.noisy, 5, ks, alphas), ne::ConfigError);
}

TEST_CASE("label propagation refuses bad input naming it", "[unit][pretrain]") {
  const auto cl = clusters(3, 10, 0.3, 0.0, 7);
  PropagationOptions o;
  o.k = 4;
  auto bad = cl.noisy;
  bad[2] = 3;
  CHECK_THROWS_AS(propagate_labels(cl.emb, bad, 3, o), ne::DataError);
  auto nan = cl.emb.clone();
  nan[1][0] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_WITH(propagate_labels(nan, cl.noisy, 3, o), Catch::Contains("NaN"));
  o.alpha = 1;
  CHECK_THROWS_WITH(propagate_labels(cl.emb, cl.noisy, 3, o), Catch::Contains("alpha"));
  o.alpha = 0.5;
  o.k = 30;  // 29 other samples
  CHECK_THROWS_AS(propagate_labels(cl.emb, cl.noisy, 3, o), ne::ConfigError);
  CHECK_THROWS_WITH(propagate_labels(cl.emb.narrow(0, 0, 5), cl.noisy, 3, {}), Catch::Contains("embedding"));
}
