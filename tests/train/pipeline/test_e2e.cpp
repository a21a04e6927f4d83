// End-to-end checks through the binary on tiny synthetic data: resume after SIGKILL gives the same
// weights as an uninterrupted run; the whole `run` pipeline writes parseable outputs, and
// co-teaching's kept set is much cleaner than the 50%-noisy labels.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <iterator>
#include <set>
#include <thread>

#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "models/checkpoint_io.h"
#include "train/methods/moe.h"
#include "test_util.h"

using namespace ne;

namespace {
const test::TempDir& e2e_workdir() { return test::process_dir("ne-e2e"); }
std::string e2e_dataset() {
  return test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 8 --frames 48 --min-length 32 "
                               "--max-length 48 --distractor-prob 0");
}
// Single-person, low-jitter variant for the pipeline test: big enough (365 training samples) that
// co-teaching at 50% noise learns within a few epochs, cheap enough for a ~3 minute run.
std::string easy_dataset() {
  return test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 24 --frames 32 --min-length 24 "
                               "--max-length 32 --persons 1 --jitter 0.004 --fidget 0.04 --drop-prob 0 "
                               "--distractor-prob 0");
}
void require_same_weights(const std::filesystem::path& a, const std::filesystem::path& b) {
  auto ma = models::load_classifier(a, torch::kCPU).second;
  auto mb = models::load_classifier(b, torch::kCPU).second;
  auto pb = mb->named_parameters(true);
  std::int64_t n = 0;
  for (auto& p : ma->named_parameters(true)) {
    INFO(p.key());
    REQUIRE(torch::equal(p.value(), pb[p.key()]));
    ++n;
  }
  auto bb = mb->named_buffers(true);
  for (auto& p : ma->named_buffers(true)) REQUIRE(torch::equal(p.value(), bb[p.key()]));
  REQUIRE(n > 10);
}
// The tiny co-teaching run the resume and side-by-side tests train (one warm-up epoch).
std::string coteach_flags(const std::string& ds, const std::string& out, int epochs) {
  return " --dataset " + ds + " --noise 0.5 --method coteach --base-channels 8 --window 16 --batch-size 16 --epochs " +
         std::to_string(epochs) + " --set schedule.warmup_epochs=1 --out " + out;
}
}  // namespace

TEST_CASE("SIGKILL mid-epoch then --resume reproduces the uninterrupted weights", "[e2e][resume]") {
  const auto ds = e2e_dataset();
  const auto out = (e2e_workdir() / "runs").string();
  const std::string common = coteach_flags(ds, out, 3);
  auto a = test::run_cli("train" + common + " --name straight");
  INFO(a.output);
  REQUIRE(a.code == 0);
  // 122 training samples / batch 16 = 7 steps per epoch: killed in epoch 2, resumes from the end of epoch 1
  auto k = test::run_cli("train" + common + " --name killed --abort-after-steps 9");
  REQUIRE(k.code == 128 + 9);
  REQUIRE(std::filesystem::exists(e2e_workdir().path / "runs/killed/state.pt"));
  REQUIRE_FALSE(std::filesystem::exists(e2e_workdir().path / "runs/killed/result.json"));
  auto again = test::run_cli("train" + common + " --name killed");
  REQUIRE(again.code == 2);  // refuses to clobber a run without --resume/--overwrite
  REQUIRE(again.output.find("--resume") != std::string::npos);
  // the killed process left its lock behind: the resume takes it over (its pid is gone)
  REQUIRE(std::filesystem::exists(e2e_workdir().path / "runs/killed/lock"));
  auto res = test::run_cli("train" + common + " --name killed --resume");
  INFO(res.output);
  REQUIRE(res.output.find("taking over a stale lock") != std::string::npos);
  REQUIRE_FALSE(std::filesystem::exists(e2e_workdir().path / "runs/killed/lock"));  // released at the end
  REQUIRE(res.code == 0);
  for (const char* f : {"net0_last.pt", "net1_last.pt", "expert.pt"})
    require_same_weights(e2e_workdir().path / "runs/straight" / f, e2e_workdir().path / "runs/killed" / f);
  // mid-epoch checkpoints every 4 steps: killed at epoch 2 step 5 -> resumes at epoch 2 batch 4
  auto k2 = test::run_cli("train" + common + " --name mid --checkpoint-every 4 --abort-after-steps 12");
  REQUIRE(k2.code == 128 + 9);
  auto r2 = test::run_cli("train" + common + " --name mid --checkpoint-every 4 --resume");
  REQUIRE(r2.code == 0);
  REQUIRE(r2.output.find("resuming") != std::string::npos);
  REQUIRE(r2.output.find("at epoch 2 batch 4") != std::string::npos);
  require_same_weights(e2e_workdir().path / "runs/straight/net0_last.pt", e2e_workdir().path / "runs/mid/net0_last.pt");
  // a changed configuration is refused
  auto bad = test::run_cli("train" + common + " --name mid --resume --lr 0.5");
  REQUIRE(bad.code == 1);
  REQUIRE(bad.output.find("another configuration") != std::string::npos);
  // metrics: one line per epoch with the co-teaching fields
  std::ifstream m(e2e_workdir().path / "runs/killed/metrics.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(m, line)) {
    auto j = nlohmann::json::parse(line);
    REQUIRE(j["epoch"] == lines);
    REQUIRE(j["kept_precision"].size() == 2);
    ++lines;
  }
  REQUIRE(lines == 3);
}

TEST_CASE("co-teaching with its two networks on two threads gives the weights of one after the other",
          "[e2e][coteach][parallel]") {
  const auto ds = e2e_dataset();
  const auto out = (e2e_workdir() / "runs").string();
  const std::string common = coteach_flags(ds, out, 2) + " --threads 1";
  auto serial = test::run_cli("train" + common + " --name pair-serial --parallel-nets off");
  INFO(serial.output);
  REQUIRE(serial.code == 0);
  REQUIRE(serial.output.find("side by side") == std::string::npos);
  auto par = test::run_cli("train" + common + " --name pair-parallel --parallel-nets on");
  INFO(par.output);
  REQUIRE(par.code == 0);
  REQUIRE(par.output.find("side by side on two threads, 1 intra-op thread(s) each") != std::string::npos);
  for (const char* f : {"net0_last.pt", "net1_last.pt", "expert.pt"})
    require_same_weights(e2e_workdir().path / "runs/pair-serial" / f, e2e_workdir().path / "runs/pair-parallel" / f);
  // the per-epoch metrics too (all but the timings)
  std::ifstream ms(e2e_workdir().path / "runs/pair-serial/metrics.jsonl"), mp(e2e_workdir().path / "runs/pair-parallel/metrics.jsonl");
  std::string ls, lp;
  int lines = 0;
  while (std::getline(ms, ls)) {
    REQUIRE(std::getline(mp, lp));
    auto a = nlohmann::json::parse(ls), b = nlohmann::json::parse(lp);
    for (const char* k : {"train_loss", "train_acc", "val_acc", "kept_precision", "kept_fraction"}) {
      INFO(k);
      REQUIRE(a.at(k) == b.at(k));
    }
    ++lines;
  }
  REQUIRE(lines == 2);
  // auto: on with one intra-op thread where the machine has two cores or more
  auto au = test::run_cli("train" + common + " --name pair-auto --epochs 1");
  REQUIRE(au.code == 0);
  REQUIRE((au.output.find("side by side") != std::string::npos) == (std::thread::hardware_concurrency() >= 2));
  // dropout draws from one generator: two threads would draw in a random order
  auto bad = test::run_cli("train" + common + " --name pair-dropout --parallel-nets on --set model.dropout=0.5");
  REQUIRE(bad.code == 2);
  REQUIRE(bad.output.find("model.dropout") != std::string::npos);
  auto bad2 = test::run_cli("train" + common + " --name pair-bad --parallel-nets sometimes");
  REQUIRE(bad2.code == 2);
  REQUIRE(bad2.output.find("auto") != std::string::npos);
}

TEST_CASE("run: the whole pipeline on a tiny synthetic dataset", "[e2e][pipeline]") {
  const auto ds = easy_dataset();
  const auto cfg = e2e_workdir() / "tiny.json";
  {
    std::ofstream f(cfg);
    f << R"({"name": "tiny", "dataset": ")" << ds << R"(",
      "noise": {"type": "symmetric", "ratio": 0.5, "seed": 3},
      "train": {"epochs": 6, "batch_size": 16, "model": {"base_channels": 8},
                "data": {"window": 16, "min_crop": 16},
                "schedule": {"kind": "step", "warmup_epochs": 1, "steps": [5]}},
      "coteach": {"method": {"num_gradual": 3}},
      "moe": {"train": {"epochs": 2, "batch_size": 16}, "cache_experts": true, "gate_base_channels": 8}})";
  }
  auto r = test::run_cli("run --config " + cfg.string() + " --out " + (e2e_workdir() / "pipe").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto root = e2e_workdir().path / "pipe/tiny";
  auto s = json::read_file(root / "summary.json");
  REQUIRE(s["noise"]["ratio"] == 0.5);
  std::set<std::string> methods;
  for (auto& row : s["rows"]) {
    methods.insert(row["method"].get<std::string>());
    REQUIRE(row["top1"].get<double>() >= 0.0);
    REQUIRE(row["top1"].get<double>() <= 1.0);
    REQUIRE(row["top5"].get<double>() >= row["top1"].get<double>());
  }
  REQUIRE(methods == std::set<std::string>{"ce", "coteach", "ensemble", "noiseerasar"});
  REQUIRE(std::filesystem::exists(root / "summary.md"));
  // the verdict: ce or NoiseEraSAR, whichever scores higher on the noisy validation split
  REQUIRE(s.contains("verdict"));
  const auto& v = s["verdict"];
  const double ce_val = v["val_acc"]["ce"], ne_val = v["val_acc"]["noiseerasar"];
  CHECK(v["choice"] == (ne_val > ce_val ? "noiseerasar" : "ce"));
  CHECK(std::filesystem::exists(v["checkpoint"].get<std::string>()));
  // score files: (N_test, K) with rows in test order
  data::Dataset d(ds);
  std::vector<std::int64_t> shape;
  npy::load<float>(root / "coteach-bone/test_scores.npy", &shape);
  REQUIRE(shape == std::vector<std::int64_t>{d.split("test").size(), 4});
  // selection report: union within [keep, 3*keep] of the data; precision above the label cleanliness
  auto sel = json::read_file(root / "select/select_report.json");
  const double frac = sel["union"]["fraction"];
  REQUIRE(frac >= 0.5 - 1e-9);
  REQUIRE(frac <= 1.0);
  REQUIRE(sel["union"]["precision"].get<double>() > 0.5);
  // one validation hold-out for every stage, and the MoE never learns from it: the clean set is
  // selected over the whole training split (validation rows included), the MoE trains on the clean
  // set minus the hold-out
  {
    const auto val = npy::load<std::int64_t>(root / "ce-joint/val_index.npy");
    REQUIRE_FALSE(val.empty());
    for (const char* stage : {"coteach-joint", "coteach-bone", "coteach-motion", "moe"})
      CHECK(npy::load<std::int64_t>(root / stage / "val_index.npy") == val);
    const std::set<std::int64_t> held(val.begin(), val.end());
    const auto clean = npy::load<std::int64_t>(root / "select/clean_indices.npy");
    const std::set<std::int64_t> kept(clean.begin(), clean.end());
    const auto moe_rows = npy::load<std::int64_t>(root / "moe/train_index.npy");
    REQUIRE_FALSE(moe_rows.empty());
    std::int64_t clean_val = 0;
    for (auto i : clean) clean_val += held.count(i);
    CHECK(clean_val > 0);  // the selector saw validation rows: the exclusion below is not vacuous
    for (auto i : moe_rows) {
      CHECK(held.count(i) == 0);
      CHECK(kept.count(i) == 1);
    }
    CHECK(static_cast<std::int64_t>(moe_rows.size()) == static_cast<std::int64_t>(clean.size()) - clean_val);
    // and the co-taught experts learned from every training row but the hold-out
    const auto expert_rows = npy::load<std::int64_t>(root / "coteach-joint/train_index.npy");
    CHECK(static_cast<std::int64_t>(expert_rows.size() + val.size()) == d.split("train").size());
  }
  // co-teaching keeps exactly int((1 - tau) * B) per batch once the ramp is over (tau = 0.5), and
  // the samples it keeps are cleaner than the labels (half of which are wrong). Which stream
  // learns within 6 epochs on this tiny set depends on the draws (with the per-batch augmentation
  // streams joint reached 0.68 / 0.68 and bone ~0.55-0.6; with the per-sample streams joint ~0.51
  // and bone higher), so asserted: the best stream's two networks >= 0.6 and all six >= 0.5 on average.
  double best = 0, sum = 0;
  for (const char* mod : {"joint", "bone", "motion"}) {
    std::ifstream m(root / (std::string("coteach-") + mod + "/metrics.jsonl"));
    std::string line, last;
    int epochs = 0;
    while (std::getline(m, line)) last = line, ++epochs;
    REQUIRE(epochs == 6);
    auto j = nlohmann::json::parse(last);
    INFO(mod << ": " << last);
    REQUIRE(j["forget_rate"].get<double>() == Approx(0.5));
    REQUIRE(j["kept_fraction"][0].get<double>() == Approx(0.5).margin(0.02));
    REQUIRE(j["kept_precision"].size() == 2);
    const double lo = std::min(j["kept_precision"][0].get<double>(), j["kept_precision"][1].get<double>());
    best = std::max(best, lo);
    sum += j["kept_precision"][0].get<double>() + j["kept_precision"][1].get<double>();
  }
  INFO("best stream's lower network " << best << ", mean " << sum / 6);
  REQUIRE(best >= 0.6);
  REQUIRE(sum / 6 >= 0.5);
  // experts are unchanged by the frozen-expert MoE stage
  // (the MoE checkpoint stores the experts' weights after training: compare with the inputs)
  auto moe = train::load_moe(root / "moe/expert.pt", torch::kCPU);
  const char* mods[3] = {"joint", "bone", "motion"};
  for (int k = 0; k < 3; ++k) {
    auto before = models::load_classifier(root / (std::string("coteach-") + mods[k] + "/expert.pt"), torch::kCPU).second;
    auto after = moe->experts[k]->named_parameters(true);
    for (auto& p : before->named_parameters(true)) REQUIRE(torch::equal(p.value(), after[p.key()]));
    auto bufs = moe->experts[k]->named_buffers(true);
    for (auto& p : before->named_buffers(true)) REQUIRE(torch::equal(p.value(), bufs[p.key()]));
  }
  // stage-level resume: a second run skips every finished stage
  auto again = test::run_cli("run --config " + cfg.string() + " --out " + (e2e_workdir() / "pipe").string());
  REQUIRE(again.code == 0);
  REQUIRE(again.output.find("stage moe: done already") != std::string::npos);
  REQUIRE(again.output.find("stage coteach-motion: done already") != std::string::npos);
  // --list-stages: every node with its inputs and state, nothing run
  const auto listed = test::run_cli("run --list-stages --config " + cfg.string() + " --out " + (e2e_workdir() / "pipe").string());
  INFO(listed.output);
  REQUIRE(listed.code == 0);
  for (const std::string stage : {"ce-joint", "coteach-joint", "coteach-bone", "coteach-motion", "select", "moe"})
    CHECK_THAT(test::stage_line(listed.output, stage), Catch::EndsWith(" done"));
  CHECK_THAT(test::stage_line(listed.output, "moe"), Catch::Contains("coteach-joint, coteach-bone, coteach-motion, select"));
  CHECK_THAT(test::stage_line(listed.output, "ensemble"), Catch::Contains("to run: recomputed on every run"));
  // a changed MoE option (not part of the MoE's training config) reruns the MoE stage alone
  {
    std::string text;
    {
      std::ifstream in(cfg);
      text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    const std::string from = R"("cache_experts": true,)";
    REQUIRE(text.find(from) != std::string::npos);
    text.replace(text.find(from), from.size(), R"("cache_experts": true, "fuse": "probs",)");
    std::ofstream(e2e_workdir() / "tiny-probs.json") << text;
  }
  const auto stale = test::run_cli("run --list-stages --config " + (e2e_workdir() / "tiny-probs.json").string() + " --out " +
                                   (e2e_workdir() / "pipe").string());
  INFO(stale.output);
  CHECK_THAT(test::stage_line(stale.output, "moe"), Catch::EndsWith("stale: its configuration changed"));
  CHECK_THAT(test::stage_line(stale.output, "coteach-motion"), Catch::EndsWith(" done"));
  auto probs = test::run_cli("run --config " + (e2e_workdir() / "tiny-probs.json").string() + " --out " +
                             (e2e_workdir() / "pipe").string());
  INFO(probs.output);
  REQUIRE(probs.code == 0);
  REQUIRE(probs.output.find("stage coteach-motion: done already") != std::string::npos);
  REQUIRE(probs.output.find("stage moe: starting") != std::string::npos);
  REQUIRE(json::read_file(root / "moe/result.json")["fuse"] == "probs");
  REQUIRE(json::read_file(root / "moe/moe_config.json")["moe"]["fuse"] == "probs");
  // eval --moe --each-expert: the MoE's own (here frozen) experts score the test split alone as
  // the co-teaching stages' experts did
  const auto ev = e2e_workdir() / "eval-each";
  auto each = test::run_cli("eval --moe --each-expert --ckpt " + (root / "moe/expert.pt").string() + " --config " +
                            (root / "coteach-joint/config.json").string() + " --eval-out " + ev.string());
  INFO(each.output);
  REQUIRE(each.code == 0);
  REQUIRE_THAT(each.output, Catch::Contains("expert bone   alone: top-1"));
  for (const char* mod : {"joint", "bone", "motion"}) {
    INFO(mod);
    auto mine = npy::load<float>(ev / (std::string("scores_") + mod + ".npy"));
    auto stage = npy::load<float>(root / (std::string("coteach-") + mod + "/test_scores.npy"));
    REQUIRE(mine.size() == stage.size());
    for (std::size_t i = 0; i < mine.size(); ++i) REQUIRE(mine[i] == Approx(stage[i]).margin(1e-5));
  }
  REQUIRE(json::read_file(ev / "metrics.json")["experts"].size() == 3);
  REQUIRE(test::run_cli("eval --each-expert --ckpt " + (root / "moe/expert.pt").string()).code != 0);
}

TEST_CASE("run --jobs 2: the independent stages as child processes give the summary of one after another",
          "[e2e][pipeline]") {
  const auto ds = easy_dataset();
  const auto cfg = e2e_workdir() / "tiny-jobs.json";
  {
    std::ofstream f(cfg);
    f << R"({"name": "tj", "dataset": ")" << ds << R"(",
      "noise": {"type": "symmetric", "ratio": 0.5, "seed": 4},
      "methods": ["ce", "sop", "noiseerasar"],
      "train": {"epochs": 1, "batch_size": 16, "model": {"base_channels": 8}, "data": {"window": 16, "min_crop": 16},
                "schedule": {"kind": "step", "warmup_epochs": 0, "steps": [1]}},
      "coteach": {"method": {"num_gradual": 1}},
      "moe": {"train": {"epochs": 1, "batch_size": 16}, "cache_experts": true, "gate_base_channels": 8}})";
  }
  // one thread everywhere (ctest sets NE_THREADS=1): the same numbers in a child as in one process
  const auto seq = test::run_cli("run --threads 1 --config " + cfg.string() + " --out " + (e2e_workdir() / "seq").string());
  INFO(seq.output);
  REQUIRE(seq.code == 0);
  const auto par = test::run_cli("run --threads 1 --jobs 2 --config " + cfg.string() + " --out " + (e2e_workdir() / "par").string());
  INFO(par.output);
  REQUIRE(par.code == 0);
  for (const std::string stage : {"ce-joint", "sop-joint", "coteach-joint", "coteach-bone", "coteach-motion"}) {
    CHECK(par.output.find("stage " + stage + ": started in a child process") != std::string::npos);
    CHECK(std::filesystem::exists(e2e_workdir().path / "par/tj" / (stage + ".log")));
    // the pass after the children finds their stages done
    CHECK(par.output.find("stage " + stage + ": done already") != std::string::npos);
  }
  // the MoE, the only training stage left once they are done, runs in the pipeline's own process
  CHECK(par.output.find("stage moe: started in a child process") == std::string::npos);
  CHECK(par.output.find("stage moe: starting") != std::string::npos);
  const auto a = json::read_file(e2e_workdir().path / "seq/tj/summary.json");
  const auto b = json::read_file(e2e_workdir().path / "par/tj/summary.json");
  REQUIRE(a["rows"].size() == b["rows"].size());
  for (std::size_t i = 0; i < a["rows"].size(); ++i) {
    INFO(a["rows"][i].dump() << " vs " << b["rows"][i].dump());
    CHECK(a["rows"][i]["method"] == b["rows"][i]["method"]);
    CHECK(a["rows"][i]["top1"] == b["rows"][i]["top1"]);
    CHECK(a["rows"][i]["top5"] == b["rows"][i]["top5"]);
  }
  CHECK(a["selection"] == b["selection"]);
  // a stage name the config does not run is refused
  const auto bad = test::run_cli("run --config " + cfg.string() + " --out " + (e2e_workdir() / "par").string() +
                                 " --only-stage coteach-elbow");
  CHECK(bad.code != 0);
  CHECK_THAT(bad.output, Catch::Contains("--only-stage coteach-elbow"));
  // one node whose training inputs are not done is refused, naming the input; nothing is trained
  const auto early = test::run_cli("run --config " + cfg.string() + " --out " + (e2e_workdir() / "early").string() +
                                   " --only-stage moe");
  INFO(early.output);
  CHECK(early.code != 0);
  CHECK_THAT(early.output, Catch::Contains("--only-stage moe: its input stage coteach-joint is not done (not run yet)"));
  CHECK(!std::filesystem::exists(e2e_workdir().path / "early/tj/coteach-joint/metrics.jsonl"));
  // a done node asked for alone is read back, not retrained
  const auto one = test::run_cli("run --config " + cfg.string() + " --out " + (e2e_workdir() / "seq").string() +
                                 " --only-stage ce-joint");
  CHECK(one.code == 0);
  CHECK_THAT(one.output, Catch::Contains("stage ce-joint: done already"));
}

TEST_CASE("a run directory in use by a live process is refused, naming the holder", "[e2e][lock]") {
  const auto ds = e2e_dataset();
  const auto dir = e2e_workdir().path / "runs-lock/busy";
  std::filesystem::create_directories(dir);
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  {
    // this test process is alive: its pid in the lock makes the directory busy
    std::ofstream(dir / "lock") << ::getpid() << " " << host << "\n";
  }
  const std::string args = "train --dataset " + ds + " --base-channels 8 --window 16 --batch-size 16 --epochs 1 --out " +
                           (e2e_workdir().path / "runs-lock").string() + " --name busy";
  auto r = test::run_cli(args);
  INFO(r.output);
  REQUIRE(r.code == 2);
  REQUIRE(r.output.find("is in use by process " + std::to_string(::getpid())) != std::string::npos);
  REQUIRE_FALSE(std::filesystem::exists(dir / "config.json"));  // nothing written beside the holder
  std::filesystem::remove(dir / "lock");
  auto ok = test::run_cli(args);
  INFO(ok.output);
  REQUIRE(ok.code == 0);
  REQUIRE_FALSE(std::filesystem::exists(dir / "lock"));
}
