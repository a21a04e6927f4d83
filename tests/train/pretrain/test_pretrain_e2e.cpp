// Label-free pretraining through the binary on a tiny synthetic dataset: the weights do not depend
// on the labels, SIGKILL + --resume reproduces the uninterrupted run, init_from loads the backbone
// bit-exact with a fresh head and refuses a mismatched file naming the keys, eval --knn reports.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <fstream>

#include "common/error.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "data/dataset.h"
#include "models/encoder_io.h"
#include "train/methods/classifier.h"
#include "train/methods/factory.h"
#include "test_util.h"

using namespace ne;

namespace {
const test::TempDir& pretrain_workdir() { return test::process_dir("ne-pretrain"); }
std::string pretrain_dataset() {
  static const std::string ds = [] {
    const auto dir = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 8 --frames 48 --min-length 32 "
                                         "--max-length 48 --distractor-prob 0");
    for (const char* n : {"--ratio 0.5 --seed 3 --name n50", "--ratio 0.8 --seed 4 --name n80"}) {
      auto r = test::run_cli("noise --dataset " + dir + " --type symmetric " + n + " --quiet");
      if (r.code != 0) throw std::runtime_error(r.output);
    }
    return dir;
  }();
  return ds;
}
std::string pretrain_flags(const std::string& name, int epochs) {
  return "pretrain --dataset " + pretrain_dataset() + " --base-channels 8 --window 16 --batch-size 16 --queue 32 "
         "--knn-k 5 --knn-every 1 --epochs " + std::to_string(epochs) + " --out " + (pretrain_workdir() / "runs").string() +
         " --name " + name;
}
std::filesystem::path run_dir(const std::string& name) { return pretrain_workdir() / ("runs/" + name); }
// Pretrains `name` once per test process (2 epochs, clean labels for the readout).
std::filesystem::path encoder(const std::string& name, const std::string& extra = "") {
  static std::set<std::string> done;
  if (!done.count(name)) {
    auto r = test::run_cli(pretrain_flags(name, 2) + extra);
    INFO(r.output);
    REQUIRE(r.code == 0);
    done.insert(name);
  }
  return run_dir(name) / "encoder.pt";
}
void require_same_entries(const std::filesystem::path& a, const std::filesystem::path& b) {
  const auto fa = models::read_backbone_file(a), fb = models::read_backbone_file(b);
  REQUIRE(fa.entries.size() == fb.entries.size());
  REQUIRE(fa.entries.size() > 20);
  for (std::size_t i = 0; i < fa.entries.size(); ++i) {
    INFO(fa.entries[i].first);
    REQUIRE(fa.entries[i].first == fb.entries[i].first);
    REQUIRE(torch::equal(fa.entries[i].second, fb.entries[i].second));
  }
}
// eval --knn of `enc` with k 5 against the n50 labels into `out` (knn.json, knn_agreement.npy)
test::RunResult eval_knn(const std::filesystem::path& enc, const std::filesystem::path& out) {
  auto r = test::run_cli("eval --ckpt " + enc.string() + " --knn --knn-k 5 --dataset " + pretrain_dataset() +
                         " --labels n50 --window 16 --eval-out " + out.string() + " --agreement-out " +
                         (out / "knn_agreement.npy").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  return r;
}
train::TrainConfig init_config(const std::string& enc) {
  train::TrainConfig c;
  c.dataset = pretrain_dataset();
  c.model.base_channels = 8;
  c.data.window = 16;
  c.init_from = enc;
  c.seed = 9;
  return c;
}
}  // namespace

TEST_CASE("pretrain never reads a label: other labels, bit-identical weights", "[smoke][pretrain]") {
  const auto clean = encoder("clean");
  const auto a = encoder("n50", " --labels n50"), b = encoder("n80", " --labels n80");
  require_same_entries(clean, a);
  require_same_entries(clean, b);
  // the outputs of a run: metrics with the loss and the kNN readout every epoch, result.json
  std::ifstream m(run_dir("n50") / "metrics.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(m, line)) {
    auto j = nlohmann::json::parse(line);
    CHECK(j["epoch"] == lines);
    CHECK(std::isfinite(j["train_loss"].get<double>()));
    CHECK(j["knn_test_top1"].get<double>() >= 0);
    CHECK(j.contains("knn_test_top1_true_labels"));  // a noisy label file: both readouts
    ++lines;
  }
  CHECK(lines == 2);
  const auto res = json::read_file(run_dir("clean") / "result.json");
  CHECK(res["encoder"] == "encoder.pt");
  CHECK_FALSE(res["last_epoch"].contains("knn_test_top1_true_labels"));  // clean labels: one readout
  for (const char* f : {"config.json", "log.txt", "state.pt"}) CHECK(std::filesystem::exists(run_dir("clean") / f));
  const auto meta = models::read_backbone_file(clean);
  CHECK(meta.kind == "noiseerasar-encoder");
  CHECK(meta.modality == "joint");
  CHECK(meta.spec.base_channels == 8);
  for (const auto& [k, v] : meta.entries) CHECK(k.rfind("fc.", 0) != 0);  // no head
}

TEST_CASE("pretrain: SIGKILL then --resume gives the uninterrupted run's encoder", "[smoke][pretrain][resume]") {
  const auto straight = encoder("clean");
  // 128 training samples / 16 = 8 steps per epoch: killed in epoch 2 at step 11, resumed from the end of epoch 1
  auto k = test::run_cli(pretrain_flags("killed", 2) + " --abort-after-steps 11");
  REQUIRE(k.code == 128 + 9);
  auto r = test::run_cli(pretrain_flags("killed", 2) + " --resume");
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE(r.output.find("resuming") != std::string::npos);
  require_same_entries(straight, run_dir("killed") / "encoder.pt");
  // mid-epoch checkpoints: killed at epoch 2 step 5 resumes at its batch 4 (queue and pointer from state.pt)
  auto k2 = test::run_cli(pretrain_flags("mid", 2) + " --checkpoint-every 4 --abort-after-steps 13");
  REQUIRE(k2.code == 128 + 9);
  auto r2 = test::run_cli(pretrain_flags("mid", 2) + " --checkpoint-every 4 --resume");
  REQUIRE(r2.code == 0);
  REQUIRE(r2.output.find("at epoch 2 batch 4") != std::string::npos);
  require_same_entries(straight, run_dir("mid") / "encoder.pt");
}

TEST_CASE("init_from: backbone bit-exact in every network, head at its fresh initialisation, mismatch refused",
          "[smoke][pretrain][init]") {
  const auto enc = encoder("clean");
  const auto file = models::read_backbone_file(enc);
  data::Dataset ds(pretrain_dataset());
  auto cfg = init_config(enc.string());
  cfg.method.name = train::MethodKind::coteach;
  auto m = train::make_method(cfg, ds, torch::kCPU);
  REQUIRE(m->num_nets() == 2);
  const auto spec = train::model_spec(cfg, ds.meta(), ds.meta().channels);
  for (int k = 0; k < 2; ++k) {
    auto own = m->net_module(k).named_parameters(true);
    auto bufs = m->net_module(k).named_buffers(true);
    for (const auto& [key, t] : file.entries) {
      INFO(key);
      REQUIRE(torch::equal(own.contains(key) ? own[key] : bufs[key], t));
    }
    torch::manual_seed(derive_seed(cfg.seed, seed_stream::kNetInit + k));  // the head a fresh network has
    auto fresh = models::make_classifier(spec)->named_parameters(true);
    REQUIRE(torch::equal(own["fc.weight"], fresh["fc.weight"]));
    REQUIRE(torch::equal(own["fc.bias"], fresh["fc.bias"]));
  }
  auto refused = [&](train::TrainConfig c, const std::string& expect) {
    try {
      train::make_method(c, ds, torch::kCPU);
      FAIL("not refused");
    } catch (const ConfigError& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(expect) != std::string::npos);
    }
  };
  auto wide = init_config(enc.string());
  wide.model.base_channels = 16;
  refused(wide, "base_channels: file 8 vs config 16");
  auto bone = init_config(enc.string());
  bone.modality = data::Modality::bone;
  refused(bone, "modality: file joint vs config bone");
  auto st = init_config(enc.string());
  st.model.backbone = models::Backbone::stgcn;
  refused(st, "backbone: file ctrgcn vs config stgcn");
}

TEST_CASE("eval --knn: kNN top-1 against given and true labels, agreement file and noise-rate estimate",
          "[smoke][pretrain][knn]") {
  const auto enc = encoder("clean");
  const auto out = pretrain_workdir() / "knn";
  const auto r = eval_knn(enc, out);
  CHECK(r.output.find("true training labels") != std::string::npos);
  CHECK(r.output.find("noise-rate estimate") != std::string::npos);
  const auto j = json::read_file(out / "knn.json");
  CHECK(j["knn_k"] == 5);
  CHECK(j.contains("knn_test_top1_true_labels"));
  CHECK(j["agreement"]["noise_rate"]["value"].get<double>() >= 0);
  const auto a = npy::load<float>(out / "knn_agreement.npy");
  data::Dataset ds(pretrain_dataset());
  REQUIRE(static_cast<std::int64_t>(a.size()) == ds.split("train").size());
  for (float v : a) CHECK((v >= 0 && v <= 1 && std::abs(v * 5 - std::round(v * 5)) < 1e-5));
  // a warm-started training run through the binary
  auto t = test::run_cli("train --dataset " + pretrain_dataset() + " --labels n50 --init-from " + enc.string() +
                         " --base-channels 8 --window 16 --batch-size 16 --epochs 1 --out " +
                         (pretrain_workdir() / "runs").string() + " --name warm");
  INFO(t.output);
  CHECK(t.code == 0);
  CHECK(t.output.find("init_from") != std::string::npos);
}

TEST_CASE("train --forget-rate knn / auto with --init-from: tau is the encoder's kNN estimate, kept on --resume",
          "[smoke][pretrain][knn]") {
  const auto enc = encoder("clean");
  // the estimate eval --knn reports for the same encoder, labels and k
  const auto kdir = pretrain_workdir() / "knn-rate";
  eval_knn(enc, kdir);
  const auto knn = json::read_file(kdir / "knn.json");
  // the default estimator is the co-occurrence test; Dawid-Skene is reported beside it
  const double want = knn["agreement"]["cooccurrence"]["value"];
  const double want_ds = knn["agreement"]["noise_rate"]["value"];
  const std::string base = "train --method coteach --dataset " + pretrain_dataset() + " --labels n50 --init-from " +
                           enc.string() + " --base-channels 8 --window 16 --batch-size 16 --epochs 1 --set "
                           "method.knn_k=5 --out " + (pretrain_workdir() / "runs").string();
  auto check_rate = [&](const std::string& name) {
    const auto dir = run_dir(name);
    const auto rep = json::read_file(dir / "noise_rate_knn.json");
    CHECK(rep["value"].get<double>() == Approx(want).margin(1e-9));
    CHECK(rep["estimator"] == "cooccurrence");
    CHECK(rep["dawid_skene"]["value"].get<double>() == Approx(want_ds).margin(1e-9));
    CHECK(rep["k"] == 5);
    CHECK(rep["labels"] == "n50");
    CHECK(json::read_file(dir / "config.json")["method"]["forget_rate"].get<double>() ==
          Approx(std::min(want, 0.95)).margin(1e-12));
  };
  // knn: killed after 3 steps, resumed: the first sitting's estimate is reused
  auto killed = test::run_cli(base + " --forget-rate knn --name rate-knn --abort-after-steps 3");
  INFO(killed.output);
  REQUIRE(killed.code != 0);
  check_rate("rate-knn");
  auto resumed = test::run_cli(base + " --forget-rate knn --name rate-knn --resume");
  INFO(resumed.output);
  REQUIRE(resumed.code == 0);
  CHECK_THAT(resumed.output, Catch::Contains("resumed: the kNN estimate"));
  // auto with --init-from is the same estimate
  auto plain = test::run_cli(base + " --forget-rate auto --name rate-auto");
  INFO(plain.output);
  REQUIRE(plain.code == 0);
  check_rate("rate-auto");
  // method.knn_estimator=dawid-skene: tau is the Dawid-Skene estimate; an unknown estimator is refused
  auto ds = test::run_cli(base + " --forget-rate knn --set method.knn_estimator=dawid-skene --name rate-ds");
  INFO(ds.output);
  REQUIRE(ds.code == 0);
  CHECK(json::read_file(run_dir("rate-ds") / "noise_rate_knn.json")["value"].get<double>() ==
        Approx(want_ds).margin(1e-9));
  auto unknown = test::run_cli(base + " --forget-rate knn --set method.knn_estimator=median --name rate-unknown");
  CHECK(unknown.code != 0);
  CHECK_THAT(unknown.output, Catch::Contains("method.knn_estimator") && Catch::Contains("median"));
  // without an encoder "knn" is refused, naming what it needs
  auto bad = test::run_cli("train --method coteach --dataset " + pretrain_dataset() + " --labels n50 --forget-rate knn "
                           "--base-channels 8 --window 16 --epochs 1 --out " + (pretrain_workdir() / "runs").string() +
                           " --name rate-bad");
  CHECK(bad.code != 0);
  CHECK_THAT(bad.output, Catch::Contains("train.init_from") && Catch::Contains("forget_rate \"knn\""));
}

TEST_CASE("pretrain and init_from through the same code for ST-GCN: its head fcn.* is left out and stays fresh",
          "[smoke][pretrain][init]") {
  const auto enc = encoder("stgcn", " --backbone stgcn");
  const auto file = models::read_backbone_file(enc);
  CHECK(file.spec.backbone == models::Backbone::stgcn);
  for (const auto& [k, v] : file.entries) CHECK(k.rfind("fcn.", 0) != 0);
  data::Dataset ds(pretrain_dataset());
  auto cfg = init_config(enc.string());
  cfg.model.backbone = models::Backbone::stgcn;
  auto m = train::make_method(cfg, ds, torch::kCPU);
  auto own = m->net_module(0).named_parameters(true);
  for (const auto& [key, t] : file.entries)
    if (own.contains(key)) REQUIRE(torch::equal(own[key], t));
  torch::manual_seed(derive_seed(cfg.seed, seed_stream::kNetInit));
  auto fresh = models::make_classifier(train::model_spec(cfg, ds.meta(), ds.meta().channels))->named_parameters(true);
  CHECK(torch::equal(own["fcn.weight"], fresh["fcn.weight"]));
}
