// The Trainer's seams for processes and faults: one process's strategy (engine/parallel.h) leaves
// every sum as it is and waits for nothing; faults come only from FaultInjection
// (engine/fault_injection.h), which no default Trainer has.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>
#include <map>

#include "common/error.h"
#include "common/fs.h"

#include "train/config.h"
#include "method_test_util.h"
#include "test_util.h"
#include "train/engine/fault_injection.h"
#include "train/engine/loaders.h"
#include "train/engine/observers.h"
#include "train/engine/parallel.h"
#include "train/engine/process_context.h"
#include "train/engine/train_state.h"
#include "train/engine/trainer.h"
#include "train/methods/ce.h"
#include "train/methods/factory.h"
#include "train/methods/moco.h"
#include "train/select/selector.h"

using namespace ne;
using namespace ne::train;
using test::tiny_spec;

namespace {
const char* kFaultSynth = "--classes 4 --subjects 4 --views 2 --reps 4 --frames 48 --min-length 32 --max-length 48";

bool same(const EpochSums& a, const EpochSums& b) {
  return a.loss == b.loss && a.samples == b.samples && a.correct == b.correct && a.steps == b.steps &&
         a.skipped == b.skipped && a.seconds == b.seconds;
}

data::Batch fault_batch(std::int64_t index) {
  data::Batch b;
  b.x = {torch::ones({2, 3, 8, 25, 1})};
  b.y = torch::zeros({2}, torch::kLong);
  b.batch_index = index;
  return b;
}
}  // namespace

TEST_CASE("single process: reduce, keep_on_writer and end_epoch are the identity", "[unit][dist]") {
  TrainConfig cfg;
  CeMethod m(tiny_spec(), cfg, torch::kCPU);
  SingleProcess one;
  EpochSums sm;
  sm.loss = 3.5, sm.samples = 7, sm.correct = 2, sm.steps = 3, sm.skipped = 1, sm.seconds = 0.25;
  const auto before = sm;
  const auto w0 = net_tensors(m, true, true);
  std::vector<torch::Tensor> w;
  for (const auto& t : w0) w.push_back(t.detach().clone());
  one.reduce(sm, m);
  one.keep_on_writer(sm, m);
  one.end_epoch(sm, m);
  one.share_networks(m);
  one.barrier();
  CHECK(same(sm, before));
  const auto w1 = net_tensors(m, true, true);
  REQUIRE(w1.size() == w.size());
  for (std::size_t i = 0; i < w.size(); ++i) CHECK(torch::equal(w1[i], w[i]));
  CHECK(one.any(true));
  CHECK_FALSE(one.any(false));
  CHECK(one.rank() == 0);
  CHECK(one.world_size() == 1);
  CHECK(one.writes());
  CHECK_FALSE(one.multi());
  CHECK(one.lr_scale() == 1.0);
  CHECK(one.step_seed(12345) == 12345);
  // outside a multi-process job the process's strategy is one process
  CHECK_FALSE(ProcessContext::of_process().parallel->multi());
  CHECK_THROWS_AS(c10d_group(), Error);
}

TEST_CASE("faults: a default Trainer has no fault hook, FaultInjection alone puts the NaN in its step", "[unit][nan]") {
  // RunOptions install no observer unless asked, and no default observer touches a batch
  CHECK(RunOptions{}.observers.empty());
  CHECK(fault_injection(FaultPlan{}) == nullptr);
  auto observers = default_observers();
  for (auto& o : label_free_observers()) observers.push_back(o);
  for (auto& o : observers) CHECK(dynamic_cast<FaultInjection*>(o.get()) == nullptr);

  // the nan-policy tests' dataset (test_nan_policy.cpp): made once per process
  data::Dataset ds(test::synth_dataset(kFaultSynth));
  TrainConfig cfg;
  CeMethod m(tiny_spec(), cfg, torch::kCPU);
  data::Loader test_loader(ds.split("test"), ds.meta().layout, loader_options(cfg, false, {data::Modality::joint}));
  const auto proc = ProcessContext::single_process();
  EpochPlanner planner(cfg, 1.0, 0.0);
  const std::vector<std::int64_t> none;
  const std::vector<data::Modality> mods{data::Modality::joint};
  const TrainContext ctx{cfg, "", ds, ds.split("train"), m, nullptr, test_loader, ds.meta().num_classes,
                         /*batches_per_epoch=*/4, none, none, mods, proc, planner};
  for (auto& o : observers) {
    auto b = fault_batch(1);
    o->before_step(ctx, 0, b);
    CHECK(torch::isfinite(b.x[0]).all().item<bool>());
  }
  FaultPlan plan;
  plan.nan_at_step = 6;  // epoch 1 (4 batches an epoch), batch 2
  auto faults = fault_injection(plan);
  REQUIRE(faults != nullptr);
  for (int e = 0; e < 3; ++e)
    for (std::int64_t i = 0; i < 4; ++i) {
      auto b = fault_batch(i);
      const auto input = b.x[0];
      faults->before_step(ctx, e, b);
      const bool poisoned = !torch::isfinite(b.x[0]).all().item<bool>();
      CHECK(poisoned == (e == 1 && i == 2));
      CHECK(torch::isfinite(input).all().item<bool>());  // the loader's tensor itself stays untouched
      if (poisoned) CHECK(std::isnan(b.x[0].view(-1)[0].item<float>()));
    }
}

namespace {
// Rank 1 of a job of two whose collectives (SingleProcess's) see this process alone: what a
// process that does not write does (its shard of every scoring pass, no file).
class SecondRank final : public SingleProcess {
 public:
  int rank() const override { return 1; }
  int world_size() const override { return 2; }
  std::string describe() const override { return "rank 1/2 (test)"; }
  std::uint64_t step_seed(std::uint64_t seed) const override { return seed + 1; }
};

// every regular file under dir: relative name -> contents
std::map<std::string, std::string> snapshot(const std::filesystem::path& dir) {
  std::map<std::string, std::string> out;
  if (!std::filesystem::exists(dir)) return out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[std::filesystem::relative(e.path(), dir).string()] = fs::read_text(e.path());
  return out;
}
}  // namespace

TEST_CASE("who writes is the run's ProcessContext: a process that does not write trains, scores and selects but "
          "changes no file", "[unit][dist]") {
  data::Dataset ds(test::synth_dataset(kFaultSynth));
  test::TempDir tmp("ne-writes");
  TrainConfig cfg;
  cfg.dataset = ds.dir().string();
  cfg.out = tmp.path.string();
  cfg.name = "run";
  cfg.epochs = 1;
  cfg.batch_size = 8;
  cfg.test_batch_size = 4;  // every process's shard of the scoring passes gets batches
  cfg.val_fraction = 0.25;
  cfg.model.base_channels = 8;
  cfg.data.window = 16;
  RunOptions ro;
  ro.context = ProcessContext::single_process();  // the writer (rank 0 of a job)
  const auto first = run_training(cfg, ro);
  const auto written = snapshot(tmp.path);
  for (const char* f : {"run/config.json", "run/result.json", "run/metrics.jsonl", "run/log.txt", "run/expert.pt",
                        "run/net0_best.pt", "run/net0_last.pt", "run/test_scores.npy", "run/train_index.npy",
                        "run/confusion.csv"})
    CHECK(written.count(f) == 1);
  // the job's second process, over the writer's directory: the same loop, nothing written
  ro.context = ProcessContext{std::make_shared<SecondRank>()};
  ro.overwrite = true;
  const auto second = run_training(cfg, ro);
  CHECK_FALSE(second.interrupted);
  CHECK(second.result.contains("expert"));  // it evaluated its share as the writer did
  CHECK(snapshot(tmp.path) == written);

  // the Selector: the second process scores its share and writes no clean set; the writer does
  SelectConfig sc;
  sc.experts.set(data::Modality::joint, {tmp / "run" / "expert.pt", {}});
  sc.keep = 0.5;
  sc.out_dir = tmp / "select";
  Selector(cfg, sc, ProcessContext{std::make_shared<SecondRank>()}).run();
  CHECK_FALSE(std::filesystem::exists(sc.out_dir));
  const auto report = Selector(cfg, sc, ProcessContext::single_process()).run();
  CHECK(std::filesystem::exists(sc.out_dir / "clean_indices.npy"));
  CHECK(report["scored"].get<std::int64_t>() == ds.split("train").size());
}

TEST_CASE("pretraining (method moco) refuses the Parallel of a multi-process job, naming why", "[unit][dist]") {
  TrainConfig cfg;
  cfg.method.name = MethodKind::moco;
  MocoMethod m(tiny_spec(), cfg, torch::kCPU);
  CHECK_NOTHROW(m.set_parallel(std::make_shared<SingleProcess>()));
  CHECK_THROWS_WITH(m.set_parallel(std::make_shared<SecondRank>()), Catch::Contains("multi-process job"));
}
