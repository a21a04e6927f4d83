// `grid` and `report` through the binary on a tiny synthetic grid (seconds a cell): listing,
// --cell N, skip on rerun, a failing cell not stopping the others, Ctrl-C then resume, report
// numbers equal to the runs' result files, PNG figures when matplotlib is there.
#include <catch2/catch.hpp>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/json_util.h"
#include "common/python_tool.h"
#include "test_util.h"

extern char** environ;

using namespace ne;
namespace sfs = std::filesystem;

namespace {

const test::TempDir& workdir() { return test::process_dir("ne-grid"); }

std::string tiny_dataset() {
  return test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 8 --frames 32 --min-length 24 --max-length 32 "
                              "--persons 1 --distractor-prob 0");
}

// datasets: the tiny one and one that does not exist (its cells fail at run time)
sfs::path write_grid(const std::string& name, const std::string& methods, const std::string& noise, int epochs) {
  const auto p = workdir() / (name + ".json");
  std::ofstream(p) << R"({"name": ")" << name << R"(",
    "run": {"train": {"epochs": )" << epochs << R"(, "batch_size": 16, "model": {"base_channels": 8},
                      "data": {"window": 16, "min_crop": 16},
                      "schedule": {"kind": "constant", "warmup_epochs": 1}},
            "coteach": {"method": {"num_gradual": 1}},
            "moe": {"train": {"epochs": 1, "batch_size": 16}, "cache_experts": true, "gate_base_channels": 8}},
    "datasets": [{"name": "tiny", "dataset": ")" << tiny_dataset() << R"("},
                 {"name": "missing", "dataset": ")" << (workdir() / "no-such-dataset").string() << R"("}],
    "methods": )" << methods << R"(, "noise": )" << noise << R"(, "seeds": [1]})";
  return p;
}

nlohmann::json status_of(const sfs::path& out, const std::string& cell) {
  return json::read_file(out / cell / "grid_cell.json");
}

}  // namespace

TEST_CASE("grid: list, --cell N, skip on rerun, failing cells recorded while the others run", "[e2e][grid]") {
  const auto cfg = write_grid("g1", R"(["ce"])", R"([{"type": "symmetric", "ratio": 0.2}, {"type": "symmetric", "ratio": 0.5}])", 2);
  const auto out = workdir() / "g1-out";
  const std::string base = "grid --config " + cfg.string() + " --out " + out.string() + " --threads 1";

  auto list = test::run_cli(base + " --list");
  INFO(list.output);
  REQUIRE(list.code == 0);
  REQUIRE_THAT(list.output, Catch::Contains("4 cells"));
  for (const char* c : {"tiny-ctrgcn-symmetric20-ce-seed1", "tiny-ctrgcn-symmetric50-ce-seed1",
                        "missing-ctrgcn-symmetric20-ce-seed1", "missing-ctrgcn-symmetric50-ce-seed1"})
    REQUIRE_THAT(list.output, Catch::Contains(c));
  REQUIRE_THAT(list.output, Catch::Contains("pending"));
  REQUIRE_FALSE(sfs::exists(out / "tiny-ctrgcn-symmetric20-ce-seed1" / "summary.json"));  // --list runs nothing

  auto one = test::run_cli(base + " --cell 1");  // tiny, 50%
  INFO(one.output);
  REQUIRE(one.code == 0);
  REQUIRE(status_of(out, "tiny-ctrgcn-symmetric50-ce-seed1")["state"] == "done");
  REQUIRE_FALSE(sfs::exists(out / "tiny-ctrgcn-symmetric20-ce-seed1" / "grid_cell.json"));
  REQUIRE(test::run_cli(base + " --cell 4").code == 2);  // out of range

  auto all = test::run_cli(base);
  INFO(all.output);
  REQUIRE(all.code == 1);  // two failed cells
  REQUIRE_THAT(all.output, Catch::Contains("cell 1 tiny-ctrgcn-symmetric50-ce-seed1: done already, skipped"));
  REQUIRE_THAT(all.output, Catch::Contains("1 done, 1 skipped (done before), 2 failed"));
  REQUIRE(status_of(out, "tiny-ctrgcn-symmetric20-ce-seed1")["state"] == "done");
  const auto failed = status_of(out, "missing-ctrgcn-symmetric50-ce-seed1");
  REQUIRE(failed["state"] == "failed");
  REQUIRE(failed["exit_code"] == 1);
  REQUIRE_THAT(failed["error"].get<std::string>(), Catch::Contains("no-such-dataset") && Catch::Contains("does not exist"));
  const auto st = json::read_file(out / "grid_status.json");
  REQUIRE(st["counts"]["done"] == 2);
  REQUIRE(st["counts"]["failed"] == 2);

  // a rerun skips the two done cells and retries the failed ones
  auto again = test::run_cli(base);
  REQUIRE(again.code == 1);
  REQUIRE_THAT(again.output, Catch::Contains("0 done, 2 skipped (done before), 2 failed"));
  auto listed = test::run_cli(base + " --list");
  REQUIRE_THAT(listed.output, Catch::Contains("failed") && Catch::Contains("done"));

  // a changed run config makes its cells stale: they run again
  std::ifstream in(cfg);
  std::stringstream ss;
  ss << in.rdbuf();
  auto text = ss.str();
  text.replace(text.find("\"batch_size\": 16"), 16, "\"batch_size\": 8");
  std::ofstream(cfg) << text;
  REQUIRE_THAT(test::run_cli(base + " --list").output, Catch::Contains("stale"));
}

TEST_CASE("grid: SIGINT stops a running cell at a checkpoint, the rerun resumes it", "[e2e][grid]") {
  const auto cfg = write_grid("g2", R"(["ce"])", R"([{"type": "symmetric", "ratio": 0.5}])", 40);
  const auto out = workdir() / "g2-out";
  const auto cell = std::string("tiny-ctrgcn-symmetric50-ce-seed1");
  std::vector<std::string> args = {NE_BINARY, "grid", "--config", cfg.string(), "--out", out.string(),
                                   "--threads", "1", "--cell", "0", "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  REQUIRE(posix_spawn(&pid, NE_BINARY, nullptr, nullptr, argv.data(), environ) == 0);
  // wait until the cell has written a few epochs' metrics, then interrupt the grid (not the cell)
  const auto metrics = out / cell / "ce-joint" / "metrics.jsonl";
  const auto t0 = std::chrono::steady_clock::now();
  auto lines = [&] {
    std::ifstream f(metrics);
    int n = 0;
    for (std::string l; std::getline(f, l);) n += !l.empty();
    return n;
  };
  while (lines() < 2 && std::chrono::steady_clock::now() - t0 < std::chrono::minutes(5))
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  REQUIRE(lines() >= 2);
  ::kill(pid, SIGINT);
  int wst = 0;
  REQUIRE(::waitpid(pid, &wst, 0) == pid);
  REQUIRE(WIFEXITED(wst));
  REQUIRE(WEXITSTATUS(wst) == 130);
  REQUIRE(status_of(out, cell)["state"] == "interrupted");
  REQUIRE(sfs::exists(out / cell / "ce-joint" / "state.pt"));  // the cell checkpointed
  REQUIRE_FALSE(sfs::exists(out / cell / "summary.json"));
  const int epochs_before = lines();
  REQUIRE(epochs_before < 40);

  auto r = test::run_cli("grid --config " + cfg.string() + " --out " + out.string() + " --threads 1 --cell 0");
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE(status_of(out, cell)["state"] == "done");
  std::ifstream log(out / cell / "grid.log");
  std::stringstream ls;
  ls << log.rdbuf();
  REQUIRE_THAT(ls.str(), Catch::Contains("stage ce-joint: resuming"));
  REQUIRE(lines() == 40);  // every epoch once: the resume continued, it did not restart
}

TEST_CASE("report: the grid's tables equal the runs' result files, and figures are PNGs when matplotlib is there", "[e2e][report]") {
  const auto cfg = write_grid("g3", R"(["ce", "noiseerasar"])", R"([{"type": "symmetric", "ratio": 0.5}])", 2);
  const auto out = workdir() / "g3-out";
  auto g = test::run_cli("grid --config " + cfg.string() + " --out " + out.string() + " --threads 1 --jobs 2");
  INFO(g.output);
  REQUIRE(g.code == 1);  // the missing dataset's cells fail; the tiny ones are done
  REQUIRE(status_of(out, "tiny-ctrgcn-symmetric50-noiseerasar-seed1")["state"] == "done");

  const auto rep = workdir() / "g3-report";
  auto r = test::run_cli("report " + out.string() + " --out " + rep.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  for (const char* f : {"report.md", "index.html", "tables.tex", "sources.csv", "runs.csv", "tables/table1-tiny.csv",
                        "tables/table3-tiny.csv", "figures/acc_vs_noise.csv", "figures/curves.csv", "figures/selection.csv",
                        "figures/qualitative.json", "figures/confusion.json"})
    REQUIRE(sfs::exists(rep / f));

  // Table I's numbers are the stages' result.json test top-1 (best-val checkpoint), in percent
  const auto ce = json::read_file(out / "tiny-ctrgcn-symmetric50-ce-seed1" / "ce-joint" / "result.json");
  const auto moe = json::read_file(out / "tiny-ctrgcn-symmetric50-noiseerasar-seed1" / "moe" / "result.json");
  std::ifstream t1(rep / "tables" / "table1-tiny.csv");
  std::map<std::string, double> value;
  std::string line;
  std::getline(t1, line);
  REQUIRE(line == "method,model_selection,symmetric 50% mean,symmetric 50% std,symmetric 50% n");
  while (std::getline(t1, line)) {
    std::stringstream ls(line);
    std::string method, rule, mean;
    std::getline(ls, method, ',');
    std::getline(ls, rule, ',');
    std::getline(ls, mean, ',');
    value[method] = std::stod(mean);
  }
  REQUIRE(value.count("ce"));
  REQUIRE(value["ce"] == Approx(100 * ce["best_val"]["top1"].get<double>()).margin(1e-4));
  REQUIRE(value["noiseerasar"] == Approx(100 * moe["best_val"]["top1"].get<double>()).margin(1e-4));
  REQUIRE(value.count("coteach-joint"));
  REQUIRE(value.count("ensemble"));
  std::ifstream src(rep / "sources.csv");
  std::stringstream ss;
  ss << src.rdbuf();
  REQUIRE_THAT(ss.str(), Catch::Contains("table1-tiny,ce,symmetric 50%") &&
                             Catch::Contains("tiny-ctrgcn-symmetric50-ce-seed1"));

  if (find_python_with("matplotlib").empty()) {
    WARN("no python3 with matplotlib here: the PNG figures are not checked");
    REQUIRE_THAT(r.output, Catch::Contains("figures not drawn"));
    return;
  }
  int pngs = 0;
  for (const auto& e : sfs::directory_iterator(rep / "figures")) {
    if (e.path().extension() != ".png") continue;
    std::ifstream f(e.path(), std::ios::binary);
    char sig[8] = {};
    f.read(sig, 8);
    REQUIRE(std::string(sig, 8) == std::string("\x89PNG\r\n\x1a\n", 8));
    REQUIRE(sfs::file_size(e.path()) > 1000);
    ++pngs;
  }
  for (const char* f : {"acc_vs_noise_tiny_ctrgcn.png", "selection.png", "qualitative.png"})
    REQUIRE(sfs::exists(rep / "figures" / f));
  REQUIRE(pngs >= 5);
  std::ifstream html(rep / "index.html");
  std::stringstream hs;
  hs << html.rdbuf();
  REQUIRE_THAT(hs.str(), Catch::Contains("<img src=\"figures/acc_vs_noise_tiny_ctrgcn.png\""));
}
