// Synchronised BatchNorm (models/sync_norm.h): two "processes" (threads with a summing reducer)
// with half a batch each normalise, update running statistics and back-propagate exactly as one
// torch BatchNorm on the whole batch.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <condition_variable>
#include <mutex>
#include <thread>

#include "models/sync_norm.h"

namespace {

// An all-reduce between two threads: each adds its tensor, waits for the other, reads the sum.
class TwoThreadSum {
 public:
  void operator()(torch::Tensor& t) {
    std::unique_lock<std::mutex> lk(mu_);
    const auto gen = gen_;
    if (arrived_ == 0) sum_ = t.clone();
    else sum_ += t;
    if (++arrived_ == 2) {
      result_ = sum_;
      arrived_ = 0;
      ++gen_;
      cv_.notify_all();
    } else {
      cv_.wait(lk, [&] { return gen_ != gen; });
    }
    t.copy_(result_);
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int arrived_ = 0;
  std::uint64_t gen_ = 0;
  torch::Tensor sum_, result_;
};

}  // namespace

TEST_CASE("sync batch-norm: two halves with a summing reducer equal one BatchNorm on the whole batch", "[unit]") {
  torch::manual_seed(3);
  const auto x = torch::randn({8, 5, 6, 4}) * 3 + 2;  // not centred: the two-pass variance matters
  const auto dy = torch::randn({8, 5, 6, 4});
  // reference: torch's BatchNorm on the whole batch
  torch::nn::BatchNorm2d ref(5);
  ref->weight.data().uniform_(0.5, 1.5);
  ref->bias.data().uniform_(-0.5, 0.5);
  auto xr = x.clone().requires_grad_(true);
  auto yr = ref->forward(xr);
  yr.backward(dy);

  TwoThreadSum sum;
  ne::models::set_norm_reducer([&](torch::Tensor& t) { sum(t); });
  ne::models::BatchNorm2d bn[2] = {ne::models::BatchNorm2d(5), ne::models::BatchNorm2d(5)};
  torch::Tensor y[2], gx[2];
  auto worker = [&](int k) {
    bn[k]->weight.data().copy_(ref->weight.data());
    bn[k]->bias.data().copy_(ref->bias.data());
    auto xs = x.narrow(0, 4 * k, 4).clone().requires_grad_(true);
    y[k] = bn[k]->forward(xs);
    y[k].backward(dy.narrow(0, 4 * k, 4));
    gx[k] = xs.grad();
  };
  std::thread t0(worker, 0), t1(worker, 1);
  t0.join();
  t1.join();
  ne::models::set_norm_reducer({});

  const auto yo = torch::cat({y[0], y[1]}).detach();
  CHECK(torch::allclose(yo, yr.detach(), 1e-5, 1e-5));
  CHECK(torch::allclose(torch::cat({gx[0], gx[1]}), xr.grad(), 1e-5, 1e-5));
  // the parameters' gradients are each half's share: their sum is the whole batch's
  CHECK(torch::allclose(bn[0]->weight.grad() + bn[1]->weight.grad(), ref->weight.grad(), 1e-5, 1e-5));
  CHECK(torch::allclose(bn[0]->bias.grad() + bn[1]->bias.grad(), ref->bias.grad(), 1e-5, 1e-5));
  for (int k = 0; k < 2; ++k) {
    CHECK(torch::allclose(bn[k]->running_mean, ref->running_mean, 1e-6, 1e-6));
    CHECK(torch::allclose(bn[k]->running_var, ref->running_var, 1e-6, 1e-6));
    CHECK(bn[k]->num_batches_tracked.item<std::int64_t>() == 1);
  }
  // without a reducer the layer is torch's BatchNorm on what it is given (half the batch)
  ne::models::BatchNorm2d plain(5);
  torch::nn::BatchNorm2d half(5);
  CHECK(torch::allclose(plain->forward(x.narrow(0, 0, 4)), half->forward(x.narrow(0, 0, 4))));
  CHECK_FALSE(torch::allclose(plain->forward(x.narrow(0, 0, 4)), yr.detach().narrow(0, 0, 4), 1e-3, 1e-3));
}

TEST_CASE("sync batch-norm: eval mode uses the running statistics and never calls the reducer", "[unit]") {
  int calls = 0;
  ne::models::set_norm_reducer([&](torch::Tensor&) { ++calls; });
  ne::models::BatchNorm1d bn(3);
  torch::nn::BatchNorm1d ref(3);
  bn->running_mean.fill_(0.5);
  ref->running_mean.fill_(0.5);
  bn->eval();
  ref->eval();
  auto x = torch::randn({4, 3, 7});
  CHECK(torch::allclose(bn->forward(x), ref->forward(x)));
  CHECK(calls == 0);
  ne::models::set_norm_reducer({});
}

#include "models/factory.h"

// CTR-GCN on random input; ST-GCN also with absent second persons (zeros). CTR-GCN's MS-TCN
// max-pool branch breaks ties between equal frames (a zero person, a still joint) by last-bit
// differences of the fused convolution, which depend on the batch size: on such input its
// gradients differ between one batch of 8 and two of 4 by ~1e-3 with or without any process
// group (test_multiprocess.cpp uses ST-GCN for its 1e-5 comparison for that reason).
TEST_CASE("sync batch-norm: a whole backbone over two halves has the gradients of one full batch", "[unit]") {
  for (const std::string name : {"ctrgcn", "stgcn", "stgcn-absent-persons"}) {
    DYNAMIC_SECTION(name) {
      ne::models::ModelSpec s;
      s.backbone = ne::models::parse_backbone(name.substr(0, name.find('-')));
      s.layout = ne::ntu25_layout();
      s.num_classes = 5;
      s.persons = 2;
      s.base_channels = 8;
      torch::manual_seed(11);
      auto full = ne::models::make_classifier(s);
      ne::models::Classifier half[2] = {ne::models::make_classifier(s), ne::models::make_classifier(s)};
      for (auto& h : half) {
        auto src = full->named_parameters(true);
        for (auto& p : h->named_parameters(true)) p.value().data().copy_(src[p.key()].data());
        auto srcb = full->named_buffers(true);
        for (auto& b : h->named_buffers(true)) b.value().copy_(srcb[b.key()]);
      }
      auto x = torch::randn({8, 3, 16, 25, 2});
      if (name == "stgcn-absent-persons") x.narrow(0, 0, 6).select(4, 1).zero_();  // as in real skeleton data
      const auto y = torch::randint(0, 5, {8}, torch::kLong);
      full->train();
      torch::nn::functional::cross_entropy(full->forward(x), y).backward();
      TwoThreadSum sum;
      ne::models::set_norm_reducer([&](torch::Tensor& t) { sum(t); });
      auto worker = [&](int k) {
        half[k]->train();
        torch::nn::functional::cross_entropy(half[k]->forward(x.narrow(0, 4 * k, 4)), y.narrow(0, 4 * k, 4)).backward();
      };
      std::thread t0(worker, 0), t1(worker, 1);
      t0.join();
      t1.join();
      ne::models::set_norm_reducer({});
      auto pf = full->named_parameters(true), p0 = half[0]->named_parameters(true), p1 = half[1]->named_parameters(true);
      double worst = 0;
      std::string where;
      for (auto& p : pf) {
        if (!p.value().grad().defined()) continue;
        // each half's loss is its own mean: the average of the halves' gradients is the full batch's
        auto g = (p0[p.key()].grad() + p1[p.key()].grad()) / 2;
        const double d = (g - p.value().grad()).abs().max().item<double>();
        if (d > worst) worst = d, where = p.key();
      }
      INFO("largest gradient difference " << worst << " at " << where);
      CHECK(worst < 5e-5);  // gradients of order 1; float sums in another order
    }
  }
}
