// The engine: learning-rate and co-teaching schedules, the validation split, metrics, the pair executor.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <set>

#include "test_util.h"

#include "common/error.h"
#include "train/config.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "train/pipeline/ensemble.h"
#include "train/pipeline/stage_runner.h"
#include "train/engine/evaluator.h"
#include "train/engine/coteach_plan.h"
#include "train/engine/lr_schedule.h"
#include "train/methods/coteach.h"
#include "train/select/selector.h"
#include "train/engine/train_state.h"
#include "train/engine/val_split.h"

using namespace ne;
using namespace ne::train;

TEST_CASE("CTR-GCN step schedule: 5-epoch linear warm-up, x0.1 at 35 and 55", "[unit][schedule]") {
  OptimConfig o;
  o.lr = 0.1;
  ScheduleConfig s;
  std::vector<double> want = {0.02, 0.04, 0.06, 0.08, 0.1};
  for (int e = 0; e < 5; ++e) REQUIRE(lr_at(o, s, 65, e) == Approx(want[e]));
  REQUIRE(lr_at(o, s, 65, 5) == Approx(0.1));
  REQUIRE(lr_at(o, s, 65, 34) == Approx(0.1));
  REQUIRE(lr_at(o, s, 65, 35) == Approx(0.01));
  REQUIRE(lr_at(o, s, 65, 54) == Approx(0.01));
  REQUIRE(lr_at(o, s, 65, 55) == Approx(0.001));
  REQUIRE(lr_at(o, s, 65, 64) == Approx(0.001));
}

TEST_CASE("co-teaching plan: constant, then linear decay to 0 and beta1 0.1 from 60%", "[unit][schedule]") {
  OptimConfig o;
  o.name = OptimizerKind::adam;
  o.lr = 1e-3;
  ScheduleConfig s;
  s.kind = ScheduleKind::coteach;
  s.decay_start = 0.6;
  // NoiseEraSAR: 55 epochs, decay start int(0.6 * 55) = 33
  REQUIRE(coteach_lr_plan(o, s, 55, 32).lr == Approx(1e-3));
  REQUIRE(coteach_lr_plan(o, s, 55, 32).beta1 == Approx(0.9));
  REQUIRE(coteach_lr_plan(o, s, 55, 33).lr == Approx(1e-3 * 22 / 22.0));
  REQUIRE(coteach_lr_plan(o, s, 55, 33).beta1 == Approx(0.1));
  REQUIRE(coteach_lr_plan(o, s, 55, 44).lr == Approx(1e-3 * 11 / 22.0));
  REQUIRE(coteach_lr_plan(o, s, 55, 54).lr == Approx(1e-3 / 22.0));
  REQUIRE_THROWS_AS(lr_at(o, s, 55, 0), Error);  // not a generic schedule
  s.kind = ScheduleKind::cosine;
  s.warmup_epochs = 5;
  o.lr = 0.1;
  REQUIRE(lr_at(o, s, 90, 5, 0.0) == Approx(0.1));
  REQUIRE(lr_at(o, s, 90, 89, 1.0) == Approx(1e-4));
}

TEST_CASE("validation split: stratified by label, disjoint, covering, seeded", "[unit][val]") {
  std::vector<std::int64_t> y;
  for (int i = 0; i < 1000; ++i) y.push_back(i % 4 == 0 ? 0 : (i % 4 == 1 ? 1 : 2));
  auto s = make_val_split(y, 3, 0.1, 7);
  std::set<std::int64_t> tr(s.train.begin(), s.train.end()), va(s.val.begin(), s.val.end());
  REQUIRE(tr.size() + va.size() == 1000);
  for (auto v : va) REQUIRE(tr.count(v) == 0);
  std::vector<int> per(3, 0);
  for (auto v : s.val) per[y[v]]++;
  REQUIRE(per[0] == 25);
  REQUIRE(per[1] == 25);
  REQUIRE(per[2] == 50);
  REQUIRE(make_val_split(y, 3, 0.1, 7).val == s.val);
  REQUIRE(make_val_split(y, 3, 0.1, 8).val != s.val);
}

TEST_CASE("metrics and ensemble: top-1/top-5, confusion, weighted softmax", "[unit][eval]") {
  auto scores = torch::tensor({{5.f, 1.f, 0.f}, {0.f, 2.f, 3.f}, {1.f, 0.f, 4.f}, {0.f, 1.f, 0.5f}});
  auto labels = torch::tensor({0, 1, 2, 1}, torch::kLong);
  auto r = score_tensor_metrics(scores, labels, 3);
  REQUIRE(r.top1 == Approx(0.75));
  REQUIRE(r.top5 == Approx(1.0));
  REQUIRE(r.confusion[1][2] == 1);
  REQUIRE(r.per_class[1] == Approx(0.5));
  auto e = ensemble_scores({scores, scores * 0}, {0.6, 0.4});
  REQUIRE(e.sum(1)[0].item<float>() == Approx(1.0f));
  REQUIRE_THROWS_AS(ensemble_scores({scores}, {0.6, 0.4}), ConfigError);
}

TEST_CASE("pair executor: both halves run, the worker keeps the caller's grad mode, errors come back", "[unit][parallel]") {
  for (bool parallel : {false, true}) {
    INFO(parallel);
    PairExecutor ex(parallel);
    REQUIRE(ex.parallel() == parallel);
    for (int rep = 0; rep < 3; ++rep) {
      int a = 0, b = 0;
      ex.run([&] { a = 1; }, [&] { b = 2; });
      REQUIRE((a == 1 && b == 2));
    }
    bool grad_a = true, grad_b = true;
    {
      torch::NoGradGuard ng;
      ex.run([&] { grad_a = torch::GradMode::is_enabled(); }, [&] { grad_b = torch::GradMode::is_enabled(); });
    }
    REQUIRE_FALSE(grad_a);
    REQUIRE_FALSE(grad_b);
    ex.run([&] { grad_a = torch::GradMode::is_enabled(); }, [&] { grad_b = torch::GradMode::is_enabled(); });
    REQUIRE((grad_a && grad_b));
    REQUIRE_THROWS_WITH(ex.run([] { throw std::runtime_error("from a"); }, [] {}), "from a");
    REQUIRE_THROWS_WITH(ex.run([] {}, [] { throw std::runtime_error("from b"); }), "from b");
    int after_a = 0, after_b = 0;
    ex.run([&] { after_a = 1; }, [&] { after_b = 10; });  // still usable after an error
    REQUIRE(after_a + after_b == 11);
  }
}

TEST_CASE("resume: a state saved before a config key existed resumes, another value does not", "[unit][resume]") {
  TrainConfig cfg;
  cfg.method.name = MethodKind::coteach;
  auto saved = resumable_config(cfg);
  CHECK(resumes_with(saved, cfg));
  // written by a version without the kNN rank keys (their defaults today)
  saved["method"].erase("small_loss_knn");
  saved["method"].erase("knn_k");
  CHECK(resumes_with(saved, cfg));
  // a different value, or a key today's code does not know, still refuses
  auto other = resumable_config(cfg);
  other["optim"]["lr"] = 0.5;
  CHECK_FALSE(resumes_with(other, cfg));
  auto unknown = resumable_config(cfg);
  unknown["method"]["from_the_future"] = 1;
  CHECK_FALSE(resumes_with(unknown, cfg));
  // the pair's threading (run --jobs 2 turns it off, --jobs 1 leaves it at auto) is not the config
  auto serial = cfg;
  serial.parallel_nets = ParallelNets::off;
  CHECK(resumes_with(resumable_config(serial), cfg));
  // and a key at a non-default value today is not assumed away
  cfg.method.knn_k = 5;
  CHECK_FALSE(resumes_with(saved, cfg));
}
