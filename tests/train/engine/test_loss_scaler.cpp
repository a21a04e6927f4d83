// fp16 training's dynamic loss scale (engine/loss_scaler.h) and its use in Method::backward_and_step:
// GradScaler's schedule, its state for --resume, a scaled fp32 step bit-identical to a plain one
// (powers of two), and an overflow that changes no weight and is not a skipped batch.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>
#include <memory>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "train/config.h"
#include "train/engine/loss_scaler.h"
#include "train/engine/train_state.h"
#include "train/methods/ce.h"
#include "method_test_util.h"
#include "test_util.h"

using namespace ne;
using namespace ne::train;
using test::bit_equal;
using test::tiny_spec;
using test::weights;

namespace {
data::Batch batch(std::uint64_t seed) {
  torch::manual_seed(seed);
  data::Batch b;
  b.x = {torch::randn({4, 3, 16, 25, 1})};
  b.y = torch::tensor({0, 1, 2, 3}, torch::kLong);
  b.index = torch::arange(4, torch::kLong);
  return b;
}

std::unique_ptr<CeMethod> fresh_method() {
  torch::manual_seed(7);  // the same initial weights every time
  return std::make_unique<CeMethod>(tiny_spec(), TrainConfig{}, torch::kCPU);
}
}  // namespace

TEST_CASE("loss scaler: GradScaler's schedule (x0.5 on an overflow, x2 after the interval's good steps)",
          "[unit][precision]") {
  LossScaler::Options o;
  o.growth_interval = 3;
  LossScaler s(o);
  CHECK(s.scale() == 65536.0);
  s.update(false);
  s.update(false);
  CHECK(s.scale() == 65536.0);  // two good steps of three
  s.update(false);
  CHECK(s.scale() == 131072.0);
  s.update(false);
  s.update(true);  // an overflow backs off and restarts the count
  CHECK(s.scale() == 65536.0);
  CHECK(s.overflow_steps() == 1);
  s.update(false);
  s.update(false);
  CHECK(s.scale() == 65536.0);
  // the state round-trips (resume), and begin_epoch clears the epoch's overflow count only
  LossScaler t(o);
  t.load(s.state());
  CHECK(t.state() == s.state());
  t.update(false);  // the third good step in a row, counted across the resume
  CHECK(t.scale() == 131072.0);
  t.begin_epoch();
  CHECK(t.overflow_steps() == 0);
  CHECK(t.scale() == 131072.0);
  // a scale that would overflow a double stays
  LossScaler::Options big;
  big.init_scale = 1e308;
  big.growth_interval = 1;
  LossScaler b(big);
  b.update(false);
  CHECK(b.scale() == 1e308);
  // what cannot work is refused, naming it
  LossScaler::Options bad;
  bad.backoff_factor = 1.0;
  CHECK_THROWS_WITH(LossScaler(bad), Catch::Contains("backoff_factor"));
  bad = {};
  bad.growth_interval = 0;
  CHECK_THROWS_AS(LossScaler(bad), ConfigError);
  CHECK_THROWS_AS(t.load(nlohmann::json{{"scale", -1.0}, {"good_steps", 0}, {"overflow_steps", 0}}), CheckpointError);
  CHECK_THROWS_WITH(t.load(nlohmann::json{{"scale", 2.0}}), Catch::Contains("good_steps"));
}

TEST_CASE("loss scaler in a step: scaled fp32 steps equal plain ones bit for bit, an overflow changes no weight",
          "[unit][precision]") {
  auto plain = fresh_method();
  auto scaled = fresh_method();
  LossScaler::Options o;
  o.init_scale = 1024.0;
  o.growth_interval = 1;  // the scale grows every step: every step runs with another power of two
  auto scaler = std::make_shared<LossScaler>(o);
  scaled->set_loss_scaler(scaler);
  REQUIRE(bit_equal(weights(*plain), weights(*scaled)));
  const auto w0 = weights(*plain);
  for (std::uint64_t step = 1; step <= 3; ++step) {
    const auto b = batch(step);
    torch::manual_seed(100 + step);
    const auto a = plain->train_step(b, 0);
    torch::manual_seed(100 + step);
    const auto c = scaled->train_step(b, 0);
    CHECK_FALSE(a.skipped);
    CHECK_FALSE(c.skipped);
    CHECK(a.loss == c.loss);  // the reported loss is the unscaled one
  }
  CHECK(scaler->scale() == 8192.0);
  CHECK_FALSE(bit_equal(weights(*plain), w0));  // they trained
  CHECK(bit_equal(weights(*plain), weights(*scaled)));

  // a scale that overflows fp32 (2^200): no weight changes, the scale halves, and the step is fp16's
  // normal course, not a non-finite batch
  LossScaler::Options huge;
  huge.init_scale = std::ldexp(1.0, 200);
  auto overflowing = std::make_shared<LossScaler>(huge);
  scaled->set_loss_scaler(overflowing);
  const auto before = weights(*scaled);
  const auto s = scaled->train_step(batch(9), 0);
  CHECK_FALSE(s.skipped);
  CHECK(std::isfinite(s.loss));
  CHECK(bit_equal(weights(*scaled), before));
  CHECK(overflowing->scale() == std::ldexp(1.0, 199));
  CHECK(overflowing->overflow_steps() == 1);
  // and the next step, with both back on the same footing, equals the plain method's step
  scaled->set_loss_scaler(scaler);
  torch::manual_seed(200);
  plain->train_step(batch(10), 0);
  torch::manual_seed(200);
  scaled->train_step(batch(10), 0);
  CHECK(bit_equal(weights(*plain), weights(*scaled)));
}

TEST_CASE("loss scaler: state.pt keeps its state for --resume, a state without one reads as none", "[unit][precision]") {
  test::TempDir d("ne-loss-scaler");
  auto m = fresh_method();
  TrainConfig cfg;
  LoopState st;
  st.loss_scaler = nlohmann::json{{"scale", 512.0}, {"good_steps", 7}, {"overflow_steps", 2}};
  save_state(d.path, *m, st, cfg, 1);
  CHECK(load_state(d.path, *m, cfg, 1).loss_scaler == st.loss_scaler);
  save_state(d.path, *m, LoopState{}, cfg, 1);
  CHECK(load_state(d.path, *m, cfg, 1).loss_scaler.is_null());
}
