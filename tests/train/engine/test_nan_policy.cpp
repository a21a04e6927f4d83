// --nan-policy at the method level: a batch whose loss is not finite changes no weight and no
// optimiser state (the step after it equals the same step of a method that never saw it), for
// every method the Trainer runs on one modality (moco: also no momentum update, no enqueued key). The loop's side (stop vs skip-batch through the
// binary) is in tests/cli/test_failure_behaviour.cpp.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>
#include <limits>

#include "data/dataset.h"
#include "train/engine/loaders.h"
#include "train/methods/factory.h"
#include "method_test_util.h"
#include "test_util.h"

using namespace ne;
using namespace ne::train;
using test::bit_equal;
using test::weights;

namespace {
// the SOP tests' dataset (tests/train/test_sop.cpp): made once per process
const char* kSynth = "--classes 4 --subjects 4 --views 2 --reps 4 --frames 48 --min-length 32 --max-length 48";

}  // namespace

TEST_CASE("nan policy: a non-finite batch updates nothing, the next step equals a run without it", "[unit][nan]") {
  const auto method = GENERATE(as<std::string>{}, "ce", "coteach", "sop", "moco");
  const bool skip = GENERATE(true, false);
  INFO(method << (skip ? " skip-batch" : " stop"));
  data::Dataset ds(test::synth_dataset(kSynth));
  TrainConfig cfg;
  cfg.method.name = parse_method_kind(method);
  cfg.method.forget_rate = ForgetRate{ForgetRate::Kind::given, 0.25};
  cfg.model.base_channels = 8;
  cfg.data.window = 16;
  cfg.batch_size = 8;
  if (method == "moco") {  // label-free pretraining: a queue smaller than this tiny training set
    cfg.pretrain = PretrainConfig{};
    cfg.pretrain->queue = 16;
    cfg.val_fraction = 0;
  }
  auto lo = loader_options(cfg, /*train=*/true, {data::Modality::joint});
  data::Loader loader(ds.split("train"), ds.meta().layout, lo);
  loader.start_epoch(0);
  auto clean = loader.next();
  REQUIRE(clean.has_value());
  data::Batch poisoned = *clean;
  poisoned.x.at(0) = clean->x.at(0).clone();
  poisoned.x.at(0).view(-1)[7] = std::numeric_limits<float>::quiet_NaN();

  torch::manual_seed(3);
  auto a = make_method(cfg, ds, torch::kCPU);
  torch::manual_seed(3);
  auto b = make_method(cfg, ds, torch::kCPU);
  a->set_skip_non_finite(skip);
  b->set_skip_non_finite(skip);
  REQUIRE(bit_equal(weights(*a), weights(*b)));
  for (auto* m : {a.get(), b.get()}) {
    m->begin_epoch(EpochPlan{0, 0.1, 0.9});
    m->set_train(true);
  }
  const auto before = weights(*a);
  torch::manual_seed(5);
  const auto s = a->train_step(poisoned, 0);
  REQUIRE(s.skipped);
  REQUIRE_FALSE(std::isfinite(s.loss));
  REQUIRE(bit_equal(weights(*a), before));  // no weight moved
  // the optimiser state (momentum, SOP's u and v) is untouched too: the next clean step of `a`
  // equals the first clean step of `b`, to the bit
  torch::manual_seed(6);
  const auto sa = a->train_step(*clean, 0);
  torch::manual_seed(6);
  const auto sb = b->train_step(*clean, 0);
  REQUIRE_FALSE(sa.skipped);
  REQUIRE(sa.loss == sb.loss);
  REQUIRE(bit_equal(weights(*a), weights(*b)));
  REQUIRE_FALSE(bit_equal(weights(*a), before));  // and that step did train
}
