// `run --branch-from` (pipeline/branch_run.h): the other run's stage folders copied with its
// directory in their JSON paths replaced, file times kept, a stage being written refused, nothing
// copied over a stage this run has.
#include <catch2/catch.hpp>

#include <fstream>

#include "common/error.h"
#include "common/json_util.h"
#include "test_util.h"
#include "train/engine/run_lock.h"
#include "train/pipeline/branch_run.h"

using namespace ne;
using namespace ne::train;
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope

TEST_CASE("branch: the run directory in JSON paths is replaced, other strings are not", "[unit][pipeline]") {
  const nlohmann::json j = {{"out", "runs/a"},
                            {"expert", "runs/a/coteach-joint/expert.pt"},
                            {"near", "runs/ab/x"},          // another run whose name starts the same
                            {"inside", "data/runs/a/x"},    // not at the start
                            {"list", {"runs/a/select", 3, nullptr}},
                            {"nested", {{"dataset", "data/nw-ucla"}, {"dir", "runs/a"}}}};
  const auto r = with_run_dir_replaced(j, "runs/a", "runs/b");
  CHECK(r["out"] == "runs/b");
  CHECK(r["expert"] == "runs/b/coteach-joint/expert.pt");
  CHECK(r["near"] == "runs/ab/x");
  CHECK(r["inside"] == "data/runs/a/x");
  CHECK(r["list"] == nlohmann::json({"runs/b/select", 3, nullptr}));
  CHECK(r["nested"]["dataset"] == "data/nw-ucla");
  CHECK(r["nested"]["dir"] == "runs/b");
}

TEST_CASE("branch: stages copied with their file times, paths rewritten, existing and locked ones refused or kept",
          "[unit][pipeline]") {
  test::TempDir d("ne-branch");
  const auto from = d / "runs" / "a", to = d / "runs" / "b";
  stdfs::create_directories(from / "coteach-joint" / "sub");
  stdfs::create_directories(from / "select");
  // the other run wrote its paths relative to its config's root ("rel/a"), and is named here by its
  // absolute path: the written form is what is replaced, in every stage (also those without a config)
  json::write_file(from / "coteach-joint" / "config.json", nlohmann::json{{"out", "rel/a"}, {"epochs", 3}});
  json::write_file(from / "coteach-joint" / "result.json", nlohmann::json{{"expert", "rel/a/coteach-joint/expert.pt"}});
  stdfs::create_directories(from / "knn");
  json::write_file(from / "knn" / "report.json", nlohmann::json{{"agreement", "rel/a/knn/agreement_joint.npy"}});
  { std::ofstream(from / "coteach-joint" / "expert.pt") << "weights"; }
  { std::ofstream(from / "coteach-joint" / "sub" / "x.bin") << "x"; }
  json::write_file(from / "select" / "select_report.json", nlohmann::json{{"size", 7}});
  const auto old = stdfs::last_write_time(from / "coteach-joint" / "result.json") - std::chrono::hours(5);
  stdfs::last_write_time(from / "coteach-joint" / "result.json", old);
  // this run already has its own select: kept; "moe" is not in the other run: nothing to copy
  stdfs::create_directories(to / "select");
  json::write_file(to / "select" / "select_report.json", nlohmann::json{{"size", 9}});
  const auto copied = branch_stages(from, to, {"knn", "coteach-joint", "select", "moe"});
  CHECK(copied == std::vector<std::string>{"knn", "coteach-joint"});
  CHECK(json::read_file(to / "knn" / "report.json")["agreement"] == (to / "knn" / "agreement_joint.npy").string());
  CHECK(json::read_file(to / "coteach-joint" / "config.json")["out"] == to.string());
  CHECK(json::read_file(to / "coteach-joint" / "config.json")["epochs"] == 3);
  CHECK(json::read_file(to / "coteach-joint" / "result.json")["expert"] == (to / "coteach-joint" / "expert.pt").string());
  CHECK(stdfs::last_write_time(to / "coteach-joint" / "result.json") == old);
  CHECK(stdfs::last_write_time(to / "coteach-joint" / "expert.pt") == stdfs::last_write_time(from / "coteach-joint" / "expert.pt"));
  CHECK(stdfs::exists(to / "coteach-joint" / "sub" / "x.bin"));
  CHECK(json::read_file(to / "select" / "select_report.json")["size"] == 9);
  CHECK_FALSE(stdfs::exists(to / ".branch-coteach-joint.tmp"));
  // the source is untouched
  CHECK(json::read_file(from / "coteach-joint" / "config.json")["out"] == "rel/a");
  CHECK_FALSE(stdfs::exists(from / "coteach-joint" / "lock"));
  // a second branch copies nothing: the stage is there now
  CHECK(branch_stages(from, to, {"coteach-joint"}).empty());

  // a stage another process is writing is refused, naming it
  stdfs::create_directories(from / "coteach-bone");
  {
    RunLock busy(from / "coteach-bone");
    std::string what;
    try {
      branch_stages(from, d / "runs" / "c", {"coteach-bone"});
    } catch (const Error& e) {
      what = e.what();
    }
    CHECK_THAT(what, Catch::Contains("coteach-bone"));
    CHECK_FALSE(stdfs::exists(d / "runs" / "c" / "coteach-bone"));
  }
  // a missing run and the run itself are refused
  REQUIRE_THROWS_WITH(branch_stages(d / "runs" / "nope", to, {"x"}), Catch::Contains("nope") && Catch::Contains("no such run"));
  REQUIRE_THROWS_WITH(branch_stages(from, from, {"x"}), Catch::Contains("this run's own directory"));
}
