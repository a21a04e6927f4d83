// The ensemble weights (fixed, chosen on validation) and stage identities.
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
#include "train/engine/lr_schedule.h"
#include "train/methods/coteach.h"
#include "train/select/selector.h"
#include "train/engine/val_split.h"

using namespace ne;
using namespace ne::train;

TEST_CASE("ensemble weights chosen on validation: keep the prior unless a grid point is strictly better", "[unit][ensemble]") {
  // stream 0 is right on every sample; streams 1 and 2 always say class 0 (wrong on all but the first)
  auto y = torch::tensor({0, 1, 2, 1}, torch::kLong);
  auto onehot = [](std::vector<std::int64_t> c, float logit) {
    return logit * torch::nn::functional::one_hot(torch::tensor(c, torch::kLong), 3).to(torch::kFloat);
  };
  // stream 0 is also more confident (softmax 0.9999 vs 0.987), so w0 = w1 + w2 = 0.5 is no tie
  std::vector<torch::Tensor> s = {onehot({0, 1, 2, 1}, 10), onehot({0, 0, 0, 0}, 5), onehot({0, 0, 0, 0}, 5)};
  double acc = 0;
  auto w = choose_ensemble_weights(s, y, {0.6, 0.6, 0.4}, 10, &acc);
  // the prior (0.375/0.375/0.25) gets 1 of 4; every sample but the first needs w0 >= w1 + w2, so the
  // first grid point (w0 ascending, then w1) with 4 of 4 is (0.5, 0, 0.5)
  REQUIRE(acc == Approx(1.0));
  REQUIRE(w.size() == 3);
  auto fused = ensemble_scores(s, w);
  REQUIRE(fused.argmax(1).eq(y).all().item<bool>());
  REQUIRE(w[0] == Approx(0.5));
  REQUIRE(w[1] == Approx(0.0));
  REQUIRE(w[2] == Approx(0.5));
  // uninformative validation (every stream equal): the prior itself is kept
  std::vector<torch::Tensor> same = {onehot({0, 1, 2, 1}, 10), onehot({0, 1, 2, 1}, 10), onehot({0, 1, 2, 1}, 10)};
  auto w2 = choose_ensemble_weights(same, y, {0.6, 0.6, 0.4}, 10, &acc);
  REQUIRE(w2 == std::vector<double>{0.6, 0.6, 0.4});
  REQUIRE(acc == Approx(1.0));
}

TEST_CASE("ensemble.choose val: the stream weights from the co-teaching stages' validation files, labels at their rows",
          "[unit][ensemble]") {
  // the dataset's own (clean) labels at the validation rows: rows whose labels differ from the
  // first rows', so reading labels by position instead of by val_index changes the choice
  const auto ds_dir = test::synth_dataset("--classes 3");
  data::Dataset ds(ds_dir);
  const auto& truth = ds.split("train").labels();
  const int K = ds.meta().num_classes;
  std::vector<std::int64_t> rows;
  for (std::int64_t i = truth.size() - 1; i >= 0 && rows.size() < 6; --i)
    if (truth[i] != 0) rows.insert(rows.begin(), i);  // six rows of classes 1 and 2, ascending
  REQUIRE(rows.size() == 6);
  test::TempDir d("ne-ensemble-val");
  // joint: always class 0 (wrong on every row); bone: right on every row; motion: right on half
  auto write_stage = [&](const std::string& m, const std::vector<std::int64_t>& pred, const std::vector<std::int64_t>& idx) {
    const auto dir = d / ("coteach-" + m);
    std::filesystem::create_directories(dir);
    std::vector<float> logits(idx.size() * K, 0.0f);
    for (std::size_t r = 0; r < idx.size(); ++r) logits[r * K + pred[r]] = 8.0f;
    npy::save(dir / "val_scores.npy", {static_cast<std::int64_t>(idx.size()), K}, logits.data());
    npy::save(dir / "val_index.npy", idx);
  };
  std::vector<std::int64_t> right, half, zero(6, 0);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    right.push_back(truth[rows[r]]);
    half.push_back(r % 2 ? truth[rows[r]] : 0);
  }
  write_stage("joint", zero, rows);
  write_stage("bone", right, rows);
  write_stage("motion", half, rows);
  nlohmann::json rep;
  const auto w = choose_stream_weights(d.path, {"joint", "bone", "motion"}, ds, "", {0.6, 0.6, 0.4}, rep);
  // every stream equally confident: a row is right when bone's weight beats the others' on it, i.e.
  // w_bone > w_joint + w_motion where motion says 0 (even rows) and w_bone + w_motion > w_joint on
  // odd rows. The prior (0.375 / 0.375 / 0.25 normalised) gets the odd rows only (3 of 6); the first
  // grid point (joint weight ascending, then bone's) with 6 of 6 is (0, 0.6, 0.4): (0, 0.5, 0.5)
  // is an exact tie on even rows, which argmax gives to class 0
  REQUIRE(w.size() == 3);
  CHECK(rep["val_samples"] == 6);
  CHECK(rep["val_acc_noisy"].get<double>() == Approx(1.0));
  CHECK(w[0] == Approx(0.0).margin(1e-12));
  CHECK(w[1] == Approx(0.6));
  CHECK(w[2] == Approx(0.4));
  // a stream whose validation rows differ, and a stream without validation scores, are refused naming the folder
  write_stage("motion", half, std::vector<std::int64_t>(rows.rbegin(), rows.rend()));
  CHECK_THROWS_WITH(choose_stream_weights(d.path, {"joint", "bone", "motion"}, ds, "", {0.6, 0.6, 0.4}, rep),
                    Catch::Contains("coteach-motion: validation rows differ"));
  std::filesystem::remove(d / "coteach-bone" / "val_scores.npy");
  CHECK_THROWS_WITH(choose_stream_weights(d.path, {"joint", "bone", "motion"}, ds, "", {0.6, 0.6, 0.4}, rep),
                    Catch::Contains("coteach-bone/val_scores.npy"));
}

TEST_CASE("a finished stage whose stored config lacks a key added since is still done, a changed value reruns it",
          "[unit][pipeline]") {
  test::TempDir d("stage-identity");
  TrainConfig c;
  c.epochs = 7;
  c.out = d.path.string();
  c.name = "st";
  // the stage as an older binary left it: no small_loss_groups / nan_policy keys (defaults 1 / stop)
  auto stored = c.to_json();
  stored["method"].erase("small_loss_groups");
  stored.erase("nan_policy");
  REQUIRE(stored != c.to_json());
  REQUIRE(complete_train_config(stored) == c.to_json());
  const auto dir = d.path / "st";
  std::filesystem::create_directories(dir);
  json::write_file(dir / "config.json", stored);
  json::write_file(dir / "result.json", nlohmann::json{{"top1", 0.5}});
  json::write_file(dir / "expert.pt", nlohmann::json::object());  // only its presence counts here
  int ran = 0;
  auto fake = [&](const RunOptions& ro) {
    ++ran;
    REQUIRE(ro.overwrite);  // no state.pt: starts over
    TrainOutcome o;
    o.run_dir = dir;
    o.result = {{"top1", 0.75}};
    return o;
  };
  REQUIRE(run_train_stage(c, false, fake)["top1"] == 0.5);
  REQUIRE(ran == 0);
  // a stored value that differs from today's (a key it has): not the same stage
  stored["method"]["small_loss_groups"] = 2;
  json::write_file(dir / "config.json", stored);
  REQUIRE(run_train_stage(c, false, fake)["top1"] == 0.75);
  REQUIRE(ran == 1);
  // a stored config with a key today's does not know cannot be read: the stage starts over
  stored = c.to_json();
  stored["frobnicate"] = 1;
  REQUIRE_THROWS_AS(complete_train_config(stored), ConfigError);
  json::write_file(dir / "config.json", stored);
  REQUIRE(run_train_stage(c, false, fake)["top1"] == 0.75);
  REQUIRE(ran == 2);
  // a stage that starts over (another config) and is interrupted after writing its identity, as
  // the Trainer does at its start, is not taken for done next time: the earlier outputs went first
  stored = c.to_json();
  stored["epochs"] = 99;
  json::write_file(dir / "config.json", stored);
  json::write_file(dir / "expert.pt", nlohmann::json::object());
  json::write_file(dir / "state.pt", nlohmann::json::object());
  REQUIRE(std::filesystem::exists(dir / "result.json"));
  auto interrupted = [&](const RunOptions&) -> TrainOutcome {
    json::write_file(dir / "config.json", c.to_json());
    throw Error("interrupted");
  };
  REQUIRE_THROWS_AS(run_train_stage(c, false, interrupted), Error);
  REQUIRE_FALSE(std::filesystem::exists(dir / "result.json"));
  REQUIRE_FALSE(std::filesystem::exists(dir / "expert.pt"));
  REQUIRE_FALSE(std::filesystem::exists(dir / "state.pt"));
  json::write_file(dir / "expert.pt", nlohmann::json::object());
  REQUIRE(run_train_stage(c, false, fake)["top1"] == 0.75);
  REQUIRE(ran == 3);
}
