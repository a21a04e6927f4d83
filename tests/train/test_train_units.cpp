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

TEST_CASE("CTR-GCN step schedule: 5-epoch linear warm-up, x0.1 at 35 and 55", "[unit][schedule]") {
  OptimConfig o;
  o.lr = 0.1;
  ScheduleConfig s;
  std::vector<double> want = {0.02, 0.04, 0.06, 0.08, 0.1};
  for (int e = 0; e < 5; ++e) REQUIRE(lr_at(o, s, 65, e).lr == Approx(want[e]));
  REQUIRE(lr_at(o, s, 65, 5).lr == Approx(0.1));
  REQUIRE(lr_at(o, s, 65, 34).lr == Approx(0.1));
  REQUIRE(lr_at(o, s, 65, 35).lr == Approx(0.01));
  REQUIRE(lr_at(o, s, 65, 54).lr == Approx(0.01));
  REQUIRE(lr_at(o, s, 65, 55).lr == Approx(0.001));
  REQUIRE(lr_at(o, s, 65, 64).lr == Approx(0.001));
}

TEST_CASE("co-teaching plan: constant, then linear decay to 0 and beta1 0.1 from 60%", "[unit][schedule]") {
  OptimConfig o;
  o.name = OptimizerKind::adam;
  o.lr = 1e-3;
  ScheduleConfig s;
  s.kind = ScheduleKind::coteach;
  s.decay_start = 0.6;
  // NoiseEraSAR: 55 epochs, decay start int(0.6 * 55) = 33
  REQUIRE(lr_at(o, s, 55, 32).lr == Approx(1e-3));
  REQUIRE(lr_at(o, s, 55, 32).beta1 == Approx(0.9));
  REQUIRE(lr_at(o, s, 55, 33).lr == Approx(1e-3 * 22 / 22.0));
  REQUIRE(lr_at(o, s, 55, 33).beta1 == Approx(0.1));
  REQUIRE(lr_at(o, s, 55, 44).lr == Approx(1e-3 * 11 / 22.0));
  REQUIRE(lr_at(o, s, 55, 54).lr == Approx(1e-3 / 22.0));
  s.kind = ScheduleKind::cosine;
  s.warmup_epochs = 5;
  o.lr = 0.1;
  REQUIRE(lr_at(o, s, 90, 5, 0.0).lr == Approx(0.1));
  REQUIRE(lr_at(o, s, 90, 89, 1.0).lr == Approx(1e-4));
}

TEST_CASE("forget-rate ramp R(T): linspace(0, tau^c, T_k) then tau", "[unit][coteach]") {
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 0) == Approx(0.0));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 1) == Approx(0.5 / 9));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 9) == Approx(0.5));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 30) == Approx(0.5));
  // the reference applies the exponent to the ramp's end value only
  REQUIRE(forget_rate_at(0.5, 10, 2.0, 9) == Approx(0.25));
  // a warm-up of W epochs on every sample shifts the ramp by W
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 4, 5) == 0.0);
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 5, 5) == 0.0);
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 6, 5) == Approx(0.5 / 9));
  REQUIRE(forget_rate_at(0.5, 10, 1.0, 14, 5) == Approx(0.5));
  REQUIRE(forget_rate_at(0.5, 10, 2.0, 10) == Approx(0.5));
}

TEST_CASE("small-loss selection keeps int((1-forget)*B) samples, each net learns from its peer's", "[unit][coteach]") {
  auto ce1 = torch::tensor({0.9f, 0.1f, 0.5f, 0.3f, 2.0f, 0.05f, 1.0f, 0.7f});
  auto ce2 = torch::tensor({0.2f, 1.5f, 0.4f, 0.1f, 0.3f, 2.5f, 0.6f, 0.9f});
  auto keep = small_loss_indices(ce1, 0.5);
  REQUIRE(keep.size(0) == 4);
  std::set<std::int64_t> k1;
  for (int i = 0; i < 4; ++i) k1.insert(keep[i].item<std::int64_t>());
  REQUIRE(k1 == std::set<std::int64_t>{5, 1, 3, 2});
  REQUIRE(small_loss_indices(ce1, 0.3).size(0) == 5);  // int(0.7 * 8) = 5
  REQUIRE(small_loss_indices(ce1, 0.0).size(0) == 8);
  auto r = coteach_losses(ce1, ce2, 0.5);
  // net 2 keeps {3, 0, 4, 2}: net 1's loss is the mean of ce1 over those
  REQUIRE(r.loss1.item<float>() == Approx((0.3f + 0.9f + 2.0f + 0.5f) / 4));
  // net 1 keeps {5, 1, 3, 2}: net 2's loss is the mean of ce2 over those
  REQUIRE(r.loss2.item<float>() == Approx((2.5f + 1.5f + 0.1f + 0.4f) / 4));
  // gradients flow only into the peer-selected samples
  auto a = ce1.clone().requires_grad_(true), b = ce2.clone().requires_grad_(true);
  auto rr = coteach_losses(a, b, 0.5);
  (rr.loss1 + rr.loss2).backward();
  REQUIRE(a.grad()[3].item<float>() == Approx(0.25f));
  REQUIRE(a.grad()[5].item<float>() == 0.f);  // kept by net 1 itself, not by its peer
  REQUIRE(b.grad()[5].item<float>() == Approx(0.25f));
}

TEST_CASE("debiased small-loss rank: a net that favours a class keeps each label's relatively likely samples",
          "[unit][coteach]") {
  // a near-chance net that predicts class 0 for everything; labels 0, 0, 1, 1
  auto p = torch::tensor({{0.95f, 0.05f}, {0.85f, 0.15f}, {0.90f, 0.10f}, {0.80f, 0.20f}});
  auto logits = p.log();
  auto y = torch::tensor({0, 0, 1, 1}, torch::kLong);
  auto ce = per_sample_ce(logits, y);
  // the plain rule keeps the two samples labelled with the favoured class
  auto plain = small_loss_indices(ce, 0.5);
  REQUIRE(std::set<std::int64_t>{plain[0].item<std::int64_t>(), plain[1].item<std::int64_t>()} ==
          std::set<std::int64_t>{0, 1});
  // rank = ce + log p_bar(y), p_bar = (0.875, 0.125)
  auto rank = debiased_rank(logits, y, ce);
  REQUIRE(rank[0].item<float>() == Approx(-std::log(0.95 / 0.875)).margin(1e-5));
  REQUIRE(rank[3].item<float>() == Approx(-std::log(0.20 / 0.125)).margin(1e-5));
  auto r = coteach_losses(ce, ce, 0.5, 1, rank, rank);
  // one sample of each label: 3 (0.20 against 0.125) and 0 (0.95 against 0.875)
  REQUIRE(r.keep1[0].item<std::int64_t>() == 3);
  REQUIRE(r.keep1[1].item<std::int64_t>() == 0);
  // the losses stay the plain CE of the kept samples
  REQUIRE(r.loss1.item<float>() == Approx((ce[3].item<float>() + ce[0].item<float>()) / 2));
  // per group (rows 0, 2 and 1, 3): p_bar of group 0 is (0.925, 0.075)
  auto rank2 = debiased_rank(logits, y, ce, 2);
  REQUIRE(rank2[2].item<float>() == Approx(-std::log(0.10 / 0.075)).margin(1e-5));
  REQUIRE(rank2[1].item<float>() == Approx(-std::log(0.85 / 0.825)).margin(1e-5));
  // a net whose mean prediction is uniform ranks as the plain rule does
  auto q = torch::tensor({{0.9f, 0.1f}, {0.1f, 0.9f}, {0.3f, 0.7f}, {0.7f, 0.3f}});
  auto ceq = per_sample_ce(q.log(), y);
  REQUIRE(torch::allclose(debiased_rank(q.log(), y, ceq), ceq + std::log(0.5)));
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

TEST_CASE("global selection: union of each modality's lowest-loss fraction", "[unit][select]") {
  std::vector<std::vector<float>> losses = {{0.1f, 0.9f, 0.8f, 0.2f, 0.7f, 0.6f, 0.5f, 0.4f, 0.3f, 1.0f},
                                            {0.9f, 0.1f, 0.8f, 0.2f, 0.7f, 0.6f, 0.5f, 0.4f, 0.3f, 1.0f},
                                            {0.9f, 0.8f, 0.1f, 0.2f, 0.7f, 0.6f, 0.5f, 0.4f, 0.3f, 1.0f}};
  std::vector<std::vector<std::int64_t>> per;
  auto u = union_of_smallest(losses, 0.2, &per);  // int(0.2 * 10) = 2 per modality
  REQUIRE(per[0] == std::vector<std::int64_t>{0, 3});
  REQUIRE(per[1] == std::vector<std::int64_t>{1, 3});
  REQUIRE(per[2] == std::vector<std::int64_t>{2, 3});
  REQUIRE(u == std::vector<std::int64_t>{0, 1, 2, 3});
  REQUIRE(union_of_smallest(losses, 1.0).size() == 10);
}

TEST_CASE("global selection per class: each noisy label keeps its own lowest-loss fraction", "[unit][select]") {
  std::vector<std::vector<float>> losses = {{0.1f, 0.2f, 0.3f, 0.4f, 0.8f, 0.9f}};
  std::vector<std::int64_t> y = {0, 0, 0, 0, 1, 1};
  std::vector<std::vector<std::int64_t>> per;
  // int(0.5 * 6) = 3 of all: label 0 only; per class int(0.5 * 4) = 2 and int(0.5 * 2) = 1
  REQUIRE(union_of_smallest(losses, 0.5) == std::vector<std::int64_t>{0, 1, 2});
  REQUIRE(union_of_smallest(losses, 0.5, &per, &y) == std::vector<std::int64_t>{0, 1, 4});
  REQUIRE(per[0] == std::vector<std::int64_t>{0, 1, 4});
  REQUIRE(union_of_smallest(losses, 1.0, nullptr, &y).size() == 6);
  std::vector<std::int64_t> short_y = {0, 1};
  REQUIRE_THROWS(union_of_smallest(losses, 0.5, nullptr, &short_y));
}

TEST_CASE("a pipeline re-run reuses a selection only with the same experts, keep fraction and rule", "[unit][select]") {
  test::TempDir d("select-current");
  SelectConfig sc;
  sc.out_dir = d.path / "select";
  sc.experts = {d.path / "j.pt", d.path / "b.pt"};
  sc.keep = 1.0 - 0.8;
  REQUIRE_FALSE(selection_is_current(sc));  // nothing there
  std::filesystem::create_directories(sc.out_dir);
  for (const auto& e : sc.experts) json::write_file(e, nlohmann::json::object());
  json::write_file(sc.out_dir / "select_report.json", nlohmann::json{{"keep", sc.keep}});  // written before per_class existed
  json::write_file(sc.out_dir / "clean_indices.npy", nlohmann::json::object());  // only its time counts here
  const auto t = std::filesystem::last_write_time(sc.out_dir / "clean_indices.npy");
  for (const auto& e : sc.experts) std::filesystem::last_write_time(e, t - std::chrono::seconds(10));
  nlohmann::json report;
  REQUIRE(selection_is_current(sc, &report));
  REQUIRE(report["keep"].get<double>() == sc.keep);  // the reused report, read once
  auto other = sc;
  other.keep = 0.3;
  nlohmann::json untouched = {{"x", 1}};
  REQUIRE_FALSE(selection_is_current(other, &untouched));
  REQUIRE(untouched == nlohmann::json{{"x", 1}});
  other = sc;
  other.per_class = true;
  REQUIRE_FALSE(selection_is_current(other));
  std::filesystem::last_write_time(sc.experts[0], t + std::chrono::seconds(10));  // a retrained expert
  REQUIRE_FALSE(selection_is_current(sc));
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

TEST_CASE("config JSON is strict and round-trips", "[unit][config]") {
  TrainConfig c;
  c.dataset = "x";
  TrainConfig d;
  d.merge_json(c.to_json(), "t");
  REQUIRE(d.to_json() == c.to_json());
  REQUIRE_THROWS_WITH(d.merge_json({{"epoch", 3}}, "cfg.json"), Catch::Contains("unknown key 'epoch'"));
  // the nearest valid key is suggested
  REQUIRE_THROWS_WITH(d.merge_json({{"epoch", 3}}, "cfg.json"), Catch::Contains("did you mean 'epochs'?"));
  REQUIRE_THROWS_WITH(d.merge_json({{"optim", {{"lr", "fast"}}}}, "cfg.json"), Catch::Contains("wrong type"));
  REQUIRE_THROWS_WITH(d.merge_json({{"optim", {{"l", 0.1}}}}, "cfg.json"), Catch::Contains("cfg.json: optim: unknown key 'l'"));
  // enumerations are parsed at the boundary: an unknown name is an error naming the key and the valid names
  REQUIRE_THROWS_WITH(d.merge_json({{"method", {{"name", "mixup"}}}}, "cfg.json"),
                      Catch::Contains("cfg.json: method: key 'name': unknown method 'mixup' (valid: ce, coteach, sop, moco)"));
  REQUIRE_THROWS_WITH(d.merge_json({{"expert_checkpoint", "best"}}, "cfg.json"), Catch::Contains("valid: best-val, last"));
  d.merge_json({{"method", {{"name", "coteach"}}}, {"schedule", {{"kind", "cosine"}}}}, "cfg.json");
  REQUIRE(d.method.name == MethodKind::coteach);
  REQUIRE(d.schedule.kind == ScheduleKind::cosine);
  REQUIRE(d.to_json()["method"]["name"] == "coteach");
}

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
