// `run` with a "pretrain" section: one label-free encoder per modality in a shared folder, reused
// by a second run on other labels; the +pretrain baseline rows; co-teaching warm-started from the
// encoders; the kNN node's agreement files and noise-rate estimate feeding tau, keep and the
// selection criterion.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "common/json_util.h"
#include "common/npy.h"
#include "list_stages_util.h"
#include "test_util.h"
#include "train/config.h"
#include "train/pipeline/pretrain_folder.h"
#include "train/select/selector.h"

using namespace ne;

namespace {
const test::TempDir& pipe_workdir() { return test::process_dir("ne-pt-pipe"); }
}  // namespace

TEST_CASE("run with pretrain: encoders shared across label files, +pretrain rows, kNN tau and selection", "[e2e][pretrain]") {
  const auto ds = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 12 --frames 32 --min-length 24 "
                                      "--max-length 32 --persons 1 --jitter 0.004 --distractor-prob 0");
  const auto cfg = pipe_workdir() / "pt.json";
  const auto shared = pipe_workdir() / "encoders";
  {
    std::ofstream f(cfg);
    f << R"({"name": "pt", "dataset": ")" << ds << R"(",
      "noise": {"type": "symmetric", "ratio": 0.5, "seed": 1},
      "methods": ["ce", "noiseerasar"],
      "train": {"epochs": 1, "batch_size": 16, "model": {"base_channels": 8}, "data": {"window": 16, "min_crop": 16},
                "schedule": {"kind": "step", "warmup_epochs": 0, "steps": [1]}},
      "pretrain": {"out": ")" << shared.string() << R"(", "knn_k": 5, "forget_rate_from_knn": true,
                   "train": {"epochs": 2, "batch_size": 16, "pretrain": {"queue": 32, "knn_every": 0}}},
      "select": {"criterion": "loss+knn", "min_votes": 2},
      "coteach": {"method": {"num_gradual": 1}},
      "moe": {"train": {"epochs": 1, "batch_size": 16}, "cache_experts": true, "gate_base_channels": 8,
              "forget_residual": true, "correct_residual": true}})";
  }
  const auto out = pipe_workdir() / "runs";
  const auto first = test::run_cli("run --threads 1 --seed 1 --config " + cfg.string() + " --out " + out.string());
  INFO(first.output);
  REQUIRE(first.code == 0);
  const auto root = out / "pt-seed1";
  const auto s = json::read_file(root / "summary.json");
  std::set<std::string> methods;
  for (const auto& r : s["rows"]) methods.insert(r["method"].get<std::string>());
  CHECK(methods == std::set<std::string>{"ce", "ce+pretrain", "coteach", "ensemble", "noiseerasar"});
  // the kNN node: one agreement per training sample and modality, in [0, 1]; an estimate in [0, 1]
  const auto knn = json::read_file(root / "knn/report.json");
  const double est = knn["estimate"]["value"];
  CHECK(est >= 0.0);
  CHECK(est <= 1.0);
  CHECK(knn["realised_noise_rate"].get<double>() == Approx(0.5).margin(0.01));
  for (const char* m : {"joint", "bone", "motion"}) {
    const auto a = npy::load<float>(root / "knn" / (std::string("agreement_") + m + ".npy"));
    REQUIRE(!a.empty());
    for (float v : a) REQUIRE((v >= 0.f && v <= 1.f));
    // co-teaching: warm-started from its modality's encoder, tau = the kNN estimate
    const auto c = json::read_file(root / (std::string("coteach-") + m) / "config.json");
    CHECK_THAT(c["init_from"].get<std::string>(), Catch::Contains(shared.string()));
    CHECK_THAT(c["init_from"].get<std::string>(), Catch::Contains(std::string("-") + m + "-"));
    CHECK(c["method"]["forget_rate"].get<double>() == Approx(est));
  }
  CHECK(s["forget_rate"]["value"].get<double>() == Approx(est));
  CHECK_THAT(s["forget_rate"]["source"].get<std::string>(), Catch::Contains("kNN"));
  const auto sel = json::read_file(root / "select/select_report.json");
  CHECK(sel["criterion"] == "loss+knn");
  // min_votes 2: the clean set is what two of the three modalities keep, inside their union
  CHECK(sel["min_votes"] == 2);
  CHECK(sel["clean"] == [&] {
    auto v = sel["by_votes"][1];
    v.erase("min_votes");
    return v;
  }());
  CHECK(sel["clean"]["size"].get<int>() <= sel["union"]["size"].get<int>());
  CHECK(npy::load<std::int64_t>(root / "select/clean_indices.npy").size() == sel["clean"]["size"].get<std::size_t>());
  CHECK(s["selection"]["min_votes"] == 2);
  // moe.forget_residual: the CM-MoE forgets the share of wrong labels the rate leaves in the clean set
  const auto clean_size = sel["clean"]["size"].get<std::int64_t>();
  CHECK(s["noiseerasar_forget_rate"].get<double>() ==
        Approx(train::residual_noise_rate(sel["scored"].get<std::int64_t>(), 1.0 - sel["keep"].get<double>(), clean_size)));
  CHECK(json::read_file(root / "moe/moe_config.json")["moe"]["forget_residual"] == true);
  // moe.correct_residual: the forward correction's rate is the same residual share
  CHECK(s["noiseerasar_noise_correction"].get<double>() == Approx(s["noiseerasar_forget_rate"].get<double>()));
  CHECK(json::read_file(root / "moe/moe_config.json")["moe"]["correct_residual"] == true);
  CHECK(json::read_file(root / "ce-pretrain-joint/config.json")["init_from"].get<std::string>().find("-joint-") !=
        std::string::npos);
  // the pretraining never reads a label: its stage config has none
  for (const auto& e : std::filesystem::directory_iterator(shared))
    CHECK(json::read_file(e.path() / "config.json")["labels"] == "");
  // a second run on other labels (seed 2: another noise draw) reuses the three encoders
  const auto second = test::run_cli("run --threads 1 --seed 2 --config " + cfg.string() + " --out " + out.string() +
                                    " --list-stages");
  INFO(second.output);
  REQUIRE(second.code == 0);
  for (const char* m : {"pretrain-joint", "pretrain-bone", "pretrain-motion"}) {
    INFO(m);
    const auto at = second.output.find(std::string("\n") + m + " ");
    REQUIRE(at != std::string::npos);
    const auto line = second.output.substr(at + 1, second.output.find('\n', at + 1) - at - 1);
    CHECK_THAT(line, Catch::EndsWith(" done"));
  }
  const auto again = test::run_cli("run --threads 1 --seed 2 --config " + cfg.string() + " --out " + out.string());
  INFO(again.output);
  REQUIRE(again.code == 0);
  for (const char* m : {"joint", "bone", "motion"})
    CHECK(again.output.find(std::string("stage pretrain-") + m + ": done already") != std::string::npos);
  CHECK(again.output.find("stage pretrain-joint: starting") == std::string::npos);
  // suspects takes the kNN agreement as evidence: a column, and its separation against the truth
  const auto sus = test::run_cli("suspects --threads 1 " + root.string());
  INFO(sus.output);
  REQUIRE(sus.code == 0);
  const auto rep = json::read_file(root / "suspects.json");
  CHECK(rep["knn_evidence"]["files"].size() == 3);
  const double auc = rep["truth"]["auc_knn_agreement"];
  CHECK((auc >= 0.0 && auc <= 1.0));
  std::ifstream csv(root / "suspects.csv");
  std::string header, row1;
  std::getline(csv, header);
  std::getline(csv, row1);
  CHECK_THAT(header, Catch::EndsWith(",knn_agreement"));
  CHECK(row1.back() != ',');  // the value is there

  // run --branch-from: a variant (another gate dropout) reuses the first run's stages, reruns the moe
  auto variant = json::read_file(cfg);
  variant["name"] = "ptb";
  variant["moe"]["gate_dropout"] = 0.2;
  const auto vcfg = pipe_workdir() / "ptb.json";
  json::write_file(vcfg, variant);
  const auto branched = test::run_cli("run --threads 1 --seed 1 --config " + vcfg.string() + " --out " + out.string() +
                                      " --branch-from " + root.string());
  INFO(branched.output);
  REQUIRE(branched.code == 0);
  CHECK_THAT(branched.output, Catch::Contains("branched from"));
  for (const char* st : {"ce-joint", "coteach-joint", "coteach-bone", "coteach-motion", "select", "knn"})
    CHECK_THAT(branched.output, Catch::Contains(std::string("stage ") + st + ": done already"));
  CHECK_THAT(branched.output, !Catch::Contains("stage moe: done already"));
  const auto vroot = out / "ptb-seed1";
  CHECK(json::read_file(vroot / "coteach-joint/result.json")["best_val"] ==
        json::read_file(root / "coteach-joint/result.json")["best_val"]);
  CHECK(json::read_file(vroot / "coteach-joint/config.json")["out"] == vroot.string());
  CHECK(json::read_file(vroot / "moe/moe_config.json")["moe"]["gate_dropout"] == 0.2);
  CHECK(json::read_file(root / "moe/moe_config.json")["moe"]["gate_dropout"] == 0.1);
}

TEST_CASE("run config: a kNN selection criterion without pretraining is refused naming the key", "[smoke][pretrain][config]") {
  test::TempDir d("ne-pt-cfg");
  const auto cfg = d / "bad.json";
  std::ofstream(cfg) << R"({"name": "x", "select": {"criterion": "knn"}})";
  const auto r = test::run_cli("run --list-stages --config " + cfg.string());
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains("select.criterion") && Catch::Contains("pretrain"));
}

TEST_CASE("run config: pretrain.coteach_knn wires the kNN node into co-teaching, a negative weight is refused",
          "[smoke][pretrain][config]") {
  test::TempDir d("ne-pt-knnrank");
  const auto ds = test::synth_dataset("--classes 4");
  auto list = [&](const std::string& name, const std::string& extra) {
    return test::list_stages(d, name, ds, R"("noise": {"type": "symmetric", "ratio": 0.5}, "pretrain": {)" + extra + "}");
  };
  const auto plain = list("plain", "");
  INFO(plain.output);
  REQUIRE(plain.code == 0);
  CHECK_THAT(test::stage_line(plain.output, "coteach-bone"), !Catch::Contains("knn"));
  const auto ranked = list("ranked", R"("coteach_knn": 2.0)");
  INFO(ranked.output);
  REQUIRE(ranked.code == 0);
  CHECK_THAT(test::stage_line(ranked.output, "coteach-bone"), Catch::Contains("pretrain-bone, knn"));
  const auto bad = list("bad", R"("coteach_knn": -0.5)");
  CHECK(bad.code != 0);
  CHECK_THAT(bad.output, Catch::Contains("pretrain.coteach_knn must be >= 0"));
}

TEST_CASE("run config: coteach's forget rate knn, or auto with pretrain.coteach, takes tau from the kNN node",
          "[smoke][pretrain][config]") {
  test::TempDir d("ne-pt-knnrate");
  const auto ds = test::synth_dataset("--classes 4");
  auto list = [&](const std::string& name, const std::string& rate, bool pretrain) {
    const auto cfg = d / (name + ".json");
    std::ofstream(cfg) << R"({"name": ")" << name << R"(", "dataset": ")" << ds << R"(", "out": ")" << d.path.string()
                       << R"(", "noise": {"type": "symmetric", "ratio": 0.5}, "coteach": {"method": {"forget_rate": ")"
                       << rate << R"(", "warmup_epochs": 1}})" << (pretrain ? R"(, "pretrain": {})" : "") << "}";
    return test::run_cli("run --list-stages --config " + cfg.string());
  };
  for (const char* rate : {"knn", "auto"}) {
    const auto r = list(std::string("k") + rate, rate, true);
    INFO(rate << "\n" << r.output);
    REQUIRE(r.code == 0);
    CHECK_THAT(test::stage_line(r.output, "coteach-motion"), Catch::Contains("pretrain-motion, knn"));
    CHECK_THAT(test::stage_line(r.output, "select"), Catch::Contains("knn"));
  }
  const auto conf = list("conf", "confident", true);  // today's estimator after the warm-up: no kNN input
  INFO(conf.output);
  REQUIRE(conf.code == 0);
  CHECK_THAT(test::stage_line(conf.output, "coteach-motion"), !Catch::Contains("knn"));
  const auto bad = list("bad", "knn", false);
  CHECK(bad.code != 0);
  CHECK_THAT(bad.output, Catch::Contains("forget_rate \"knn\"") && Catch::Contains("\"pretrain\" section"));
}

TEST_CASE("pretrain folder names stay stable across versions: a stored encoder's config hashes to its own name",
          "[unit][pretrain]") {
  // the config.json of a pretraining made before TrainConfig gained method.small_loss_knn and
  // precision (runs/pretrain/nw-ucla-joint-5875938d): today's code must find that folder again,
  // or every run would pretrain anew; a key added later fails this until pretrain_folder_name
  // leaves it out at its default
  const auto file = std::filesystem::path(NE_TEST_DATA) / "train" / "pretrain_joint_config.json";
  const auto stored = json::read_file(file);
  train::TrainConfig c;
  c.merge_json(stored, file.string());
  CHECK(train::pretrain_folder_name(c) == stored.at("name").get<std::string>());
  // a change that alters the weights changes the name; where it is written does not
  auto wider = c;
  wider.model.base_channels *= 2;
  CHECK(train::pretrain_folder_name(wider) != train::pretrain_folder_name(c));
  auto elsewhere = c;
  elsewhere.out = "/somewhere/else";
  elsewhere.threads = 7;
  CHECK(train::pretrain_folder_name(elsewhere) == train::pretrain_folder_name(c));
}
