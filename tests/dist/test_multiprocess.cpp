// Multi-process data parallelism through the binary: 2 processes on 127.0.0.1 with Gloo.
//  - co-teaching with --sync-bn: both ranks end with bit-identical networks, equal (1e-5) to one
//    process with the global batch and the same per-group small-loss rule (method.small_loss_groups);
//  - `select` over 2 processes writes the same clean index set as 1 process;
//  - a rank killed mid-run makes the other exit non-zero within --dist-timeout;
//  - `bench --procs 2` reports gradient buckets started while backward ran.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <chrono>
#include <fstream>
#include <random>
#include <sstream>

#include "common/fs.h"
#include "test_util.h"

namespace {

namespace stdfs = std::filesystem;

int free_port() {
  std::random_device rd;
  return 20000 + static_cast<int>(rd() % 20000);
}

std::string slurp(const stdfs::path& p) { return stdfs::exists(p) ? ne::fs::read_text(p) : std::string(); }

// Launches `world` processes of `noiseerasar ARGS` as torchrun would (RANK, WORLD_SIZE, ...), waits
// for all; returns each rank's exit code, logs in dir/rank<R>.log.
std::vector<int> launch(int world, const std::string& args, const stdfs::path& dir) {
  const int port = free_port();
  std::string script = "cd " + dir.string() + "\n";
  for (int r = 0; r < world; ++r)
    script += "( RANK=" + std::to_string(r) + " WORLD_SIZE=" + std::to_string(world) + " LOCAL_RANK=" +
              std::to_string(r) + " MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " " + NE_BINARY +
              " " + args + " > rank" + std::to_string(r) + ".log 2>&1; echo $? > rank" + std::to_string(r) + ".rc ) & ";
  script += "wait";
  std::ofstream(dir / "launch.sh") << script << "\n";
  std::system(("bash " + (dir / "launch.sh").string()).c_str());
  std::vector<int> rc;
  for (int r = 0; r < world; ++r) {
    auto s = slurp(dir / ("rank" + std::to_string(r) + ".rc"));
    rc.push_back(s.empty() ? -1 : std::stoi(s));
  }
  return rc;
}

std::vector<torch::Tensor> load_list(const stdfs::path& p) {
  std::vector<torch::Tensor> v;
  torch::load(v, p.string());
  return v;
}

std::string tiny_dataset() {
  return ne::test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 8 --frames 48 --min-length 32 --seed 3");
}

// co-teaching, tiny ST-GCN (CTR-GCN's max-pool branch makes gradients depend on the batch size's
// last bits on still frames: test_sync_norm.cpp), forget rate tau from the start, no dropout, one
// step per epoch (114 training samples, global batch 112). Why one step: training on these tiny
// batches amplifies any float reordering exponentially, so more steps measure chaos, not the
// engine: one process with 1 thread against the same process with 2 threads already differs by
// 8e-5 after 4 steps and 2e-2 after 14 (lr 0.05); the 2-process run differs by 5e-6 after 2 steps.
std::string coteach_args(const std::string& ds, const std::string& out, int batch, int groups) {
  return "train --dataset " + ds + " --noise 0.4 --method coteach --backbone stgcn --base-channels 8 --window 16 --epochs 2 "
         "--batch-size " + std::to_string(batch) + " --set method.num_gradual=1 --set method.small_loss_groups=" +
         std::to_string(groups) + " --lr 0.05 --val-fraction 0.1 --seed 5 --name ct --out " + out + " --quiet";
}

}  // namespace

TEST_CASE("distributed: 2 Gloo processes with --sync-bn train co-teaching as 1 process with the global batch",
          "[e2e][dist]") {
  ne::test::TempDir tmp("ne-dist");
  const auto ds = tiny_dataset();
  // one process, global batch 112, the small-loss rule per group of 56 (what each of 2 processes does)
  const auto one = ne::test::run_cli(coteach_args(ds, (tmp / "one").string(), 112, 2) + " --test-rank-weights " +
                                     (tmp / "w1").string());
  REQUIRE(one.code == 0);
  // 10 KiB buckets: dozens of gradient all-reduces start during backward, between the sync-bn
  // all-reduces that backward itself makes
  auto rc = launch(2, coteach_args(ds, (tmp / "two").string(), 56, 1) + " --sync-bn --bucket-cap-mb 0.01 --dist-timeout 120 --test-rank-weights " +
                          (tmp / "w2").string(), tmp.path);
  INFO(slurp(tmp / "rank0.log") << slurp(tmp / "rank1.log"));
  REQUIRE(rc == std::vector<int>{0, 0});

  const auto r0 = load_list(tmp / "w2" / "rank0.pt"), r1 = load_list(tmp / "w2" / "rank1.pt");
  const auto s1 = load_list(tmp / "w1" / "rank0.pt");
  REQUIRE(r0.size() == r1.size());
  REQUIRE(r0.size() == s1.size());
  double worst = 0;
  for (std::size_t i = 0; i < r0.size(); ++i) {
    CHECK(torch::equal(r0[i], r1[i]));  // the same averaged gradients, the same steps
    worst = std::max(worst, (r0[i].to(torch::kDouble) - s1[i].to(torch::kDouble)).abs().max().item<double>());
  }
  // not bit-equal to one process: the batch statistics and gradient sums add in another order
  INFO("largest difference to the 1-process run: " << worst);
  CHECK(worst < 1e-5);
  CHECK(worst > 0);  // the two runs are not the same code path (a 0 would mean the test compares nothing)

  // only rank 0 wrote the run; its metrics describe the global batch, as the 1-process run's
  CHECK(stdfs::exists(tmp / "two" / "ct" / "result.json"));
  const auto m1 = slurp(tmp / "one" / "ct" / "metrics.jsonl"), m2 = slurp(tmp / "two" / "ct" / "metrics.jsonl");
  auto last_line = [](const std::string& s) {
    auto t = s.substr(0, s.find_last_not_of('\n') + 1);
    return nlohmann::json::parse(t.substr(t.find_last_of('\n') + 1));
  };
  const auto l1 = last_line(m1), l2 = last_line(m2);
  CHECK(l1["kept_fraction"] == l2["kept_fraction"]);
  CHECK(l1["kept_precision"] == l2["kept_precision"]);
  CHECK(std::abs(l1["train_loss"].get<double>() - l2["train_loss"].get<double>()) < 1e-5);
  CHECK(l1["val_acc"] == l2["val_acc"]);
  CHECK_THAT(slurp(tmp / "rank0.log") + ne::test::run_cli("train --help").output, Catch::Contains("--sync-bn"));

  SECTION("select over 2 processes keeps the same clean set as 1 process") {
    const auto expert = (tmp / "two" / "ct" / "expert.pt").string();
    auto sel = [&](const std::string& out) {
      return "select --dataset " + ds + " --labels symmetric-0.40-seed1 --joint " + expert +
             " --keep 0.6 --set test_batch_size=16 --select-out " + out + " --quiet";
    };
    // a test batch of 16 gives several batches, so each process scores a different share
    const auto single = ne::test::run_cli(sel((tmp / "sel1").string()));
    REQUIRE(single.code == 0);
    auto src = launch(2, sel((tmp / "sel2").string()) + " --dist-timeout 120", tmp.path);
    INFO(slurp(tmp / "rank0.log") << slurp(tmp / "rank1.log"));
    REQUIRE(src == std::vector<int>{0, 0});
    CHECK(slurp(tmp / "sel1" / "clean_indices.npy") == slurp(tmp / "sel2" / "clean_indices.npy"));
    CHECK_FALSE(slurp(tmp / "sel2" / "clean_indices.npy").empty());
    auto j1 = nlohmann::json::parse(slurp(tmp / "sel1" / "select_report.json"));
    auto j2 = nlohmann::json::parse(slurp(tmp / "sel2" / "select_report.json"));
    CHECK(j1["union"] == j2["union"]);
  }
}

TEST_CASE("distributed: a killed rank makes the other exit non-zero within the timeout", "[e2e][dist]") {
  ne::test::TempDir tmp("ne-dist-kill");
  const auto ds = tiny_dataset();
  const int port = free_port();
  const std::string args = "train --dataset " + ds + " --base-channels 8 --window 16 --epochs 200 --batch-size 4 "
                           "--name k --out " + (tmp / "runs").string() + " --dist-timeout 30";
  auto env = [&](int r) {
    return "RANK=" + std::to_string(r) + " WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " ";
  };
  // rank 1 is killed once rank 0 reports its first epoch; then rank 0's exit is timed
  const std::string script =
      "cd " + tmp.path.string() + "\n" + env(0) + NE_BINARY + " " + args + " > rank0.log 2>&1 &\np0=$!\n" + env(1) +
      NE_BINARY + " " + args + " > rank1.log 2>&1 &\np1=$!\n"
      "for i in $(seq 1 600); do grep -q 'epoch 1/200' runs/k/log.txt 2>/dev/null && break; sleep 0.2; done\n"
      "kill -9 $p1\nt0=$(date +%s%N)\nwait $p0\nrc=$?\nt1=$(date +%s%N)\n"
      "echo \"$rc $(( (t1 - t0) / 1000000 ))\" > result\n";  // milliseconds
  std::ofstream(tmp / "kill.sh") << script;
  std::system(("bash " + (tmp / "kill.sh").string()).c_str());
  const auto res = slurp(tmp / "result");
  INFO(res << "\n" << slurp(tmp / "rank0.log"));
  REQUIRE(!res.empty());
  const int rc = std::stoi(res.substr(0, res.find(' ')));
  const double secs = std::stod(res.substr(res.find(' ') + 1)) / 1000.0;
  CHECK(rc == 1);
  CHECK(secs < 30 + 10);
  CHECK_THAT(slurp(tmp / "rank0.log"), Catch::Contains("[dist]") && Catch::Contains("another process of the job exited"));
}

TEST_CASE("distributed: --scale-lr multiplies the learning rate by the number of processes", "[e2e][dist]") {
  ne::test::TempDir tmp("ne-dist-lr");
  const auto ds = tiny_dataset();
  auto args = [&](const std::string& name, const std::string& extra) {
    return "train --dataset " + ds + " --backbone stgcn --base-channels 8 --window 16 --epochs 1 --batch-size 28 "
           "--name " + name + " --out " + (tmp / "runs").string() + " --dist-timeout 120 " + extra;
  };
  auto first_lr = [&](const std::string& name) {
    const auto text = slurp(tmp / "runs" / name / "metrics.jsonl");
    return nlohmann::json::parse(text.substr(0, text.find('\n')))["lr"].get<double>();
  };
  REQUIRE(launch(2, args("plain", ""), tmp.path) == std::vector<int>{0, 0});
  REQUIRE(launch(2, args("scaled", "--scale-lr"), tmp.path) == std::vector<int>{0, 0});
  CHECK(first_lr("scaled") == Approx(2 * first_lr("plain")));
  CHECK_THAT(slurp(tmp / "rank0.log"), Catch::Contains("--scale-lr: learning rate x2"));
  // the configuration keeps the base rate (a resume or a 1-process rerun sees the same config)
  const auto cp = nlohmann::json::parse(slurp(tmp / "runs" / "plain" / "config.json"));
  const auto cs = nlohmann::json::parse(slurp(tmp / "runs" / "scaled" / "config.json"));
  CHECK(cp["optim"]["lr"] == cs["optim"]["lr"]);
}

TEST_CASE("distributed: SIGINT to one rank stops both at the same step, and --resume on both ends as an uninterrupted run",
          "[e2e][dist]") {
  ne::test::TempDir tmp("ne-dist-resume");
  const auto ds = tiny_dataset();
  auto args = [&](const std::string& out, const std::string& extra) {
    return "train --dataset " + ds + " --noise 0.4 --method coteach --backbone stgcn --base-channels 8 --window 16 "
           "--epochs 3 --batch-size 28 --name r --out " + (tmp / out).string() + " --dist-timeout 120 " + extra;
  };
  REQUIRE(launch(2, args("full", "--test-rank-weights " + (tmp / "wf").string()), tmp.path) == std::vector<int>{0, 0});
  // interrupted: SIGINT to rank 0 only, once it has finished epoch 1
  const int port = free_port();
  auto env = [&](int r) {
    return "RANK=" + std::to_string(r) + " WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " ";
  };
  const std::string script =
      "cd " + tmp.path.string() + "\n" + env(0) + NE_BINARY + " " + args("cut", "") + " > cut0.log 2>&1 &\np0=$!\n" +
      env(1) + NE_BINARY + " " + args("cut", "") + " > cut1.log 2>&1 &\np1=$!\n"
      "for i in $(seq 1 600); do grep -q 'epoch 1/3' cut/r/log.txt 2>/dev/null && break; sleep 0.1; done\n"
      "kill -INT $p0\nwait $p0; echo $? > cut0.rc\nwait $p1; echo $? > cut1.rc\n";
  std::ofstream(tmp / "cut.sh") << script;
  std::system(("bash " + (tmp / "cut.sh").string()).c_str());
  INFO(slurp(tmp / "cut0.log") << slurp(tmp / "cut1.log"));
  CHECK(slurp(tmp / "cut0.rc") == "130\n");
  CHECK(slurp(tmp / "cut1.rc") == "130\n");  // the other rank stopped with it, not by a timeout
  REQUIRE(stdfs::exists(tmp / "cut" / "r" / "state.pt"));
  REQUIRE_FALSE(stdfs::exists(tmp / "cut" / "r" / "result.json"));
  // a checkpoint written mid-epoch by 2 processes is refused to 1 process, naming why (each
  // process's place in its shard depends on the number of processes)
  if (slurp(tmp / "cut0.log").find("interrupted at epoch 2 batch 1") != std::string::npos) {
    stdfs::copy(tmp / "cut", tmp / "cut-copy", stdfs::copy_options::recursive);
    const auto one = ne::test::run_cli(args("cut-copy", "--resume"));
    CHECK(one.code != 0);
    CHECK_THAT(one.output, Catch::Contains("written mid-epoch (epoch 2 batch 1) by a job of 2 process(es)"));
  } else {
    WARN("the interrupt did not land mid-epoch 2 this time; the 1-process refusal was not checked");
  }
  REQUIRE(launch(2, args("cut", "--resume --test-rank-weights " + (tmp / "wc").string()), tmp.path) ==
          std::vector<int>{0, 0});
  const auto a = load_list(tmp / "wf" / "rank0.pt"), b = load_list(tmp / "wc" / "rank0.pt"),
             c = load_list(tmp / "wc" / "rank1.pt");
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(torch::equal(a[i], b[i]));
    CHECK(torch::equal(b[i], c[i]));
  }
  // the interrupted epoch's metrics count every process's steps once, before and after the cut
  auto lines = [&](const std::string& run) {
    std::vector<nlohmann::json> v;
    std::istringstream in(slurp(tmp / run / "r" / "metrics.jsonl"));
    for (std::string l; std::getline(in, l);)
      if (!l.empty()) v.push_back(nlohmann::json::parse(l));
    return v;
  };
  const auto mf = lines("full"), mc = lines("cut");
  REQUIRE(mf.size() == 3);
  REQUIRE(mc.size() == 3);
  for (std::size_t e = 0; e < 3; ++e) {
    INFO("epoch " << e << ": " << mf[e].dump() << " vs " << mc[e].dump());
    CHECK(mf[e]["train_acc"] == mc[e]["train_acc"]);
    CHECK(std::abs(mf[e]["train_loss"].get<double>() - mc[e]["train_loss"].get<double>()) < 1e-12);
    CHECK(mf[e]["kept_fraction"] == mc[e]["kept_fraction"]);
    CHECK(mf[e]["kept_precision"] == mc[e]["kept_precision"]);
    CHECK(mf[e]["val_acc"] == mc[e]["val_acc"]);
  }
}

TEST_CASE("distributed: bench --procs 2 starts gradient buckets while backward runs, or after it with --no-overlap",
          "[e2e][dist]") {
  const std::string args = "bench --procs 2 --backbone stgcn --width 8 --frames 16 --batch 4 --steps 2 --warmup 1 "
                           "--bucket-cap-mb 0.01 --json";
  for (const bool overlap : {true, false}) {
    const auto r = ne::test::run_cli(args + (overlap ? "" : " --no-overlap"));
    INFO(r.output);
    REQUIRE(r.code == 0);
    nlohmann::json j;
    std::istringstream lines(r.output);
    for (std::string line; std::getline(lines, line);) {
      auto one = nlohmann::json::parse(line, nullptr, false);
      if (!one.is_discarded() && one.is_object() && one.contains("procs")) j = one;
    }
    REQUIRE(j.is_object());
    REQUIRE(j["multi"]["per_rank"].size() == 2);
    CHECK(j["scaling"].get<double>() > 0);
    for (const auto& rank : j["multi"]["per_rank"]) {
      if (overlap) {
        // ST-GCN width 8 in 10 KiB buckets: 28 here, all but the last started before backward had
        // produced every gradient
        CHECK(rank["overlap"]["buckets"].get<int>() >= 4);
        CHECK(rank["overlap"]["buckets_started_during_backward"].get<int>() >= 1);
        CHECK(rank["overlap"]["buckets_started_during_backward"].get<int>() < rank["overlap"]["buckets"].get<int>());
      } else {
        CHECK(rank["overlap"] == "off (--no-overlap)");
      }
    }
  }
}
