// Label-free pretraining, unit level: the InfoNCE value against a hand-computed case, the queue's
// FIFO update with wrap-around, the momentum update, the two views' seeding, and the kNN label
// agreement and kNN noise-rate estimate on hand-made embeddings.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>
#include <map>
#include <set>

#include "common/error.h"
#include "common/rng.h"
#include "models/encoder_io.h"
#include "train/select/knn.h"
#include "train/pretrain/moco.h"
#include "train/pretrain/views.h"
#include "train/select/knn_agreement.h"

using namespace ne;
using namespace ne::train;

namespace {
torch::Tensor rows2(std::initializer_list<float> v) { return torch::tensor(std::vector<float>(v)).view({-1, 2}); }
models::ModelSpec pretrain_spec() {
  models::ModelSpec s;
  s.num_classes = 4;
  s.base_channels = 8;
  return s;
}
}  // namespace

TEST_CASE("InfoNCE: the MoCo logits [q.k, q.queue] / t and in-batch negatives, against hand-computed values",
          "[unit][pretrain]") {
  const auto q = rows2({1, 0, 0, 1}), k = rows2({0.6f, 0.8f, 0.8f, 0.6f});
  const auto queue = rows2({1, 0, 0, -1});
  // t = 0.5. Row 0: positive 0.6 / 0.5 = 1.2, negatives 1 / 0.5 = 2 and 0; row 1: positive 1.2,
  // negatives 0 and -2. Loss of a row: -positive + log(sum of exp over all its logits).
  const double row0 = -1.2 + std::log(std::exp(1.2) + std::exp(2.0) + std::exp(0.0));
  const double row1 = -1.2 + std::log(std::exp(1.2) + std::exp(0.0) + std::exp(-2.0));
  CHECK(info_nce(q, k, queue, 0.5).item<double>() == Approx((row0 + row1) / 2).epsilon(1e-6));
  // in-batch: row 0's logits [q0.k0, q0.k1] / t = [1.2, 1.6] (positive first), row 1's [1.6, 1.2] (positive second)
  const double b0 = -1.2 + std::log(std::exp(1.2) + std::exp(1.6)), b1 = -1.2 + std::log(std::exp(1.6) + std::exp(1.2));
  CHECK(info_nce(q, k, torch::empty({0, 2}), 0.5).item<double>() == Approx((b0 + b1) / 2).epsilon(1e-6));
  // a lower temperature sharpens: a positive that is the best match gives a smaller loss
  CHECK(info_nce(q, q, queue.neg(), 0.1).item<double>() < info_nce(q, q, queue.neg(), 1.0).item<double>());
}

TEST_CASE("queue: first in, first out, wrapping around at its end", "[unit][pretrain]") {
  auto queue = torch::zeros({5, 2});
  auto ptr = torch::tensor(std::vector<std::int64_t>{3});
  enqueue(queue, ptr, rows2({1, 1, 2, 2, 3, 3}));
  CHECK(ptr.item<std::int64_t>() == 1);
  CHECK(torch::equal(queue, rows2({3, 3, 0, 0, 0, 0, 1, 1, 2, 2})));
  enqueue(queue, ptr, rows2({4, 4, 5, 5}));
  CHECK(ptr.item<std::int64_t>() == 3);
  CHECK(torch::equal(queue, rows2({3, 3, 4, 4, 5, 5, 1, 1, 2, 2})));
  enqueue(queue, ptr, rows2({6, 6}));  // the oldest row (3's, written first) goes first
  CHECK(torch::equal(queue, rows2({3, 3, 4, 4, 5, 5, 6, 6, 2, 2})));
  auto empty = torch::zeros({0, 2});
  auto p0 = torch::zeros({1}, torch::kLong);
  enqueue(empty, p0, rows2({1, 1}));  // in-batch negatives: no queue, nothing kept
  CHECK(p0.item<std::int64_t>() == 0);
}

TEST_CASE("momentum update: key = m * key + (1 - m) * query exactly, the key side starts as a copy", "[unit][pretrain]") {
  PretrainConfig p;
  p.queue = 8;
  p.proj_hidden = 16;
  p.proj_out = 8;
  MocoNet net(pretrain_spec(), p, 3);
  auto kp = net->encoder_k->named_parameters(true);
  for (auto& q : net->encoder_q->named_parameters(true)) {
    REQUIRE(torch::equal(q.value(), kp[q.key()]));
    REQUIRE_FALSE(kp[q.key()].requires_grad());
  }
  CHECK(torch::allclose(net->queue.norm(2, 1), torch::ones({8}), 1e-5, 1e-6));
  for (auto& t : net->query_parameters()) CHECK(t.requires_grad());
  const auto n_backbone = net->encoder_q->parameters().size() - 2;  // without fc.weight and fc.bias
  CHECK(net->query_parameters().size() == n_backbone + net->head_q->parameters().size());
  // move the query side, then one momentum step
  {
    torch::NoGradGuard ng;
    for (auto& t : net->query_parameters()) t.add_(torch::randn_like(t));
  }
  std::map<std::string, torch::Tensor> before;
  for (auto& k : net->head_k->named_parameters(true)) before[k.key()] = k.value().clone();
  net->momentum_update(0.9);
  auto hq = net->head_q->named_parameters(true);
  for (auto& k : net->head_k->named_parameters(true)) {
    const auto expect = before[k.key()] * 0.9 + hq[k.key()] * (1.0 - 0.9);
    CHECK(torch::equal(k.value(), expect));
    CHECK_FALSE(torch::equal(k.value(), before[k.key()]));
  }
  auto a = torch::tensor({1.0f, 2.0f}), b = torch::tensor({3.0f, -1.0f});
  momentum_update({a}, {b}, 0.75);
  CHECK(torch::equal(a, torch::tensor({1.5f, 1.25f})));  // 0.75 * 1 + 0.25 * 3, 0.75 * 2 - 0.25
}

TEST_CASE("views: a temporal crop is a window of the reflected sequence, same seeds give the same views", "[unit][pretrain]") {
  auto x = torch::arange(12, torch::kFloat).view({1, 1, 12, 1, 1});
  std::vector<float> padded = {1, 0};
  for (int t = 0; t < 12; ++t) padded.push_back(static_cast<float>(t));
  padded.push_back(11), padded.push_back(10);
  std::set<int> starts;
  for (std::uint64_t s = 0; s < 40; ++s) {
    Rng rng(s);
    auto c = temporal_crop(x, 6, rng).reshape({-1});  // 12 / 6 = 2 frames reflected each side
    int found = -1;
    for (int st = 0; st <= 4; ++st)
      if (torch::equal(c, torch::tensor(std::vector<float>(padded.begin() + st, padded.begin() + st + 12)))) found = st;
    REQUIRE(found >= 0);
    starts.insert(found);
  }
  CHECK(starts.size() == 5);  // every shift 0..2 * pad occurs
  Rng r0(1), r1s(1);
  auto one = torch::randn({1, 3, 4, 5, 2});
  CHECK(torch::equal(shear(one, 0.0, r0), one));  // amplitude 0: off
  // shear 0.5: x' = S x with unit diagonal, |off-diagonal| < 0.5
  auto sheared = shear(torch::eye(3).view({1, 3, 3, 1, 1}), 0.5, r1s).view({3, 3});
  CHECK(torch::equal(sheared.diagonal(), torch::ones({3})));
  CHECK((sheared - torch::eye(3)).abs().max().item<float>() < 0.5f);
  PretrainConfig p;
  auto batch = torch::randn({3, 3, 18, 25, 2});
  auto seeded = [](std::uint64_t base) {
    std::vector<Rng> r;
    for (std::uint64_t i = 0; i < 3; ++i) r.emplace_back(base + i);
    return r;
  };
  auto r1 = seeded(10), r2 = seeded(10), r3 = seeded(20);
  auto v1 = augment_view(batch, p, r1), v2 = augment_view(batch, p, r2), v3 = augment_view(batch, p, r3);
  CHECK(v1.sizes() == batch.sizes());
  CHECK(torch::equal(v1, v2));
  CHECK_FALSE(torch::equal(v1, v3));
  CHECK_FALSE(torch::equal(v1, batch));
}

TEST_CASE("kNN label agreement: exact shares on a six-point example", "[unit][knn]") {
  // unit vectors at 0, 10, 25, 90, 100 and 130 degrees; with k = 2 each point's neighbours are
  // 0: {1, 2}, 1: {0, 2}, 2: {1, 0}, 3: {4, 5}, 4: {3, 5}, 5: {4, 3}
  std::vector<float> deg = {0, 10, 25, 90, 100, 130}, xy;
  for (float d : deg) xy.push_back(std::cos(d * 3.14159265f / 180)), xy.push_back(std::sin(d * 3.14159265f / 180));
  auto emb = torch::tensor(xy).view({6, 2}) * 3.0;  // cosine: the scale does not matter
  const std::vector<std::int64_t> labels = {0, 0, 0, 1, 1, 0};
  const auto nn = cosine_knn(emb, emb, 2, true);
  CHECK(torch::equal(nn.index, torch::tensor(std::vector<std::int64_t>{1, 2, 0, 2, 1, 0, 4, 5, 3, 5, 4, 3}).view({6, 2})));
  const auto a = knn_label_agreement(emb, labels, 2);
  const std::vector<float> expect = {1, 1, 1, 0.5f, 0.5f, 0};
  CHECK(a == expect);
  const auto d = knn_label_distribution(emb, labels, 2, 2);
  CHECK(std::vector<float>(d.begin() + 10, d.end()) == std::vector<float>{0, 1});  // point 5: both neighbours say 1
  CHECK_THROWS_AS(knn_label_agreement(emb, labels, 6), ConfigError);  // only 5 other points
  // kNN classification: a query at 3 degrees has neighbours 0, 1, 2 (all label 0)
  auto query = torch::tensor({std::cos(0.05236f), std::sin(0.05236f)}).view({1, 2});
  CHECK(knn_predict(emb, labels, query, 3, 2).item<std::int64_t>() == 0);
  CHECK(knn_predict(emb, {1, 1, 1, 0, 0, 0}, query, 3, 2).item<std::int64_t>() == 1);
}

TEST_CASE("kNN noise-rate estimate: within 0.05 of the realised rate on tight clusters", "[unit][knn]") {
  const int C = 10, per = 60, N = C * per;
  torch::manual_seed(5);
  auto centres = torch::nn::functional::normalize(torch::randn({C, 32}), torch::nn::functional::NormalizeFuncOptions().dim(1));
  auto truth = torch::arange(N, torch::kLong).div(per, "floor");
  auto emb = centres.index_select(0, truth) + 0.05 * torch::randn({N, 32});
  for (double r : {0.2, 0.5, 0.8}) {
    std::vector<std::int64_t> given(N);
    for (int i = 0; i < N; ++i) given[i] = i / per;
    std::vector<std::int64_t> order(N);
    for (int i = 0; i < N; ++i) order[i] = i;
    Rng rng(static_cast<std::uint64_t>(100 * r));
    rng.shuffle(order);
    const auto flips = static_cast<int>(r * N);
    for (int j = 0; j < flips; ++j) {  // always to another class
      auto& y = given[order[j]];
      y = (y + 1 + rng.randint(C - 1)) % C;
    }
    int wrong = 0;
    for (int i = 0; i < N; ++i) wrong += given[i] != i / per;
    const double realised = double(wrong) / N;
    const auto est = estimate_noise_rate_knn(emb, given, C, 20, 7, 20);
    INFO("r " << r << " realised " << realised << " estimate " << est.value << " [" << est.low << ", " << est.high << "]");
    CHECK(std::abs(est.value - realised) <= 0.05);
    CHECK(est.low <= est.value);
    CHECK(est.value <= est.high);
    CHECK(est.samples == N);
    // the per-sample posterior that the own label is right separates the flipped samples
    const auto post = knn_clean_posterior(emb, given, C, 20);
    double clean_mean = 0, flipped_mean = 0;
    for (int i = 0; i < N; ++i) (given[i] == i / per ? clean_mean : flipped_mean) += post[i];
    clean_mean /= N - wrong, flipped_mean /= wrong;
    INFO("mean posterior: clean " << clean_mean << " flipped " << flipped_mean);
    CHECK(clean_mean > 3 * flipped_mean);
    if (r <= 0.5) CHECK((clean_mean > 0.9 && flipped_mean < 0.1));  // at 80% a true class holds 0.2 of a neighbourhood: less sure
  }
}
