// Gradient averaging overlapped with backward (dist/grad_reducer.h), in one process with a fake
// all-reduce: the buckets start in order while backward runs, and the averaged gradients are
// exactly those of a plain backward.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <stdexcept>

#include "dist/grad_reducer.h"
#include "models/factory.h"

namespace {

// a fake all-reduce over two identical processes: the sum is twice the local gradient
struct Recorder {
  std::vector<int> order;
  std::vector<std::int64_t> sizes;
  ne::dist::GradReducer::Launch launch() {
    return [this](int index, torch::Tensor& flat) -> std::function<void()> {
      order.push_back(index);
      sizes.push_back(flat.numel());
      return [&flat] { flat.mul_(2); };
    };
  }
};

}  // namespace

TEST_CASE("grad reducer: a CTR-GCN's buckets start in order during backward and average to plain backward's gradients",
          "[unit]") {
  ne::models::ModelSpec s;
  s.num_classes = 5;
  s.base_channels = 8;
  torch::manual_seed(4);
  auto model = ne::models::make_classifier(s);
  model->train();
  const auto x = torch::randn({4, 3, 16, 25, 2});
  const auto y = torch::randint(0, 5, {4}, torch::kLong);
  auto params = model->parameters();
  torch::nn::functional::cross_entropy(model->forward(x), y).backward();
  std::vector<torch::Tensor> want;
  for (auto& p : params) want.push_back(p.grad().clone());
  for (auto& p : params) p.mutable_grad() = torch::Tensor();

  auto loss = torch::nn::functional::cross_entropy(model->forward(x), y);
  const auto used = ne::dist::params_in_graph(loss, params);
  for (bool u : used) REQUIRE(u);
  Recorder rec;
  ne::dist::GradReducer red(params, used, 16 << 10, 4 << 10, 2.0, rec.launch());
  REQUIRE(red.buckets() > 5);
  red.backward(loss);
  // every bucket once, in bucket order; most of them before backward had produced every gradient
  REQUIRE(rec.order.size() == static_cast<std::size_t>(red.buckets()));
  for (std::size_t i = 0; i < rec.order.size(); ++i) REQUIRE(rec.order[i] == static_cast<int>(i));
  CHECK(red.launched_early() >= red.buckets() / 2);
  CHECK(red.launched_early() < red.buckets());  // the last one waits for the last gradient
  CHECK(rec.sizes.front() <= (4 << 10) / 4);
  std::int64_t total = 0;
  for (auto n : rec.sizes) total += n;
  std::int64_t numel = 0;
  for (auto& p : params) numel += p.numel();
  CHECK(total == numel);
  for (std::size_t i = 0; i < params.size(); ++i) REQUIRE(torch::equal(params[i].grad(), want[i]));
}

TEST_CASE("grad reducer: unused, elsewhere-used, accumulated and duplicated parameters", "[unit]") {
  auto a = torch::randn({3}).requires_grad_(true);
  auto b = torch::randn({2}).requires_grad_(true);  // used on another process only
  auto c = torch::randn({4}).requires_grad_(true);  // used nowhere
  auto loss = (a * a).sum();
  const std::vector<torch::Tensor> params{a, b, c, a};
  const auto local = ne::dist::params_in_graph(loss, params);
  CHECK(local == std::vector<bool>{true, false, false, true});
  a.mutable_grad() = torch::ones({3});  // accumulation onto an existing gradient
  Recorder rec;
  ne::dist::GradReducer red(params, {true, true, false, true}, 1 << 20, 1 << 20, 2.0, rec.launch());
  red.backward(loss);
  REQUIRE(rec.sizes == std::vector<std::int64_t>{5});  // a once, b; not c
  CHECK(torch::allclose(a.grad(), 1 + 2 * a.detach(), 0, 0));
  REQUIRE(b.grad().defined());
  CHECK(torch::equal(b.grad(), torch::zeros({2})));
  CHECK_FALSE(c.grad().defined());
}

TEST_CASE("grad reducer: a failing all-reduce leaves no hook behind", "[unit]") {
  auto a = torch::randn({3}).requires_grad_(true);
  auto throwing = [](int, torch::Tensor&) -> std::function<void()> { throw std::runtime_error("peer gone"); };
  {
    ne::dist::GradReducer red({a}, {true}, 1 << 20, 1 << 20, 1.0, throwing);
    REQUIRE_THROWS_WITH(red.backward((a * 2).sum()), Catch::Contains("peer gone"));
  }
  a.mutable_grad() = torch::Tensor();
  (a * 3).sum().backward();  // a hook left on `a` would call the dead reducer here
  CHECK(torch::equal(a.grad(), torch::full({3}, 3.0f)));
}
