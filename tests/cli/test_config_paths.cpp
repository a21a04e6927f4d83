// Paths inside a config resolve against its "root" (common/config_root.h, docs/configs.md): the
// shipped grid runs from another working directory, and a run's missing dataset is named with the
// path tried and both bases.
#include <catch2/catch.hpp>

#include "common/json_util.h"
#include "test_util.h"

using namespace ne;
namespace sfs = std::filesystem;

namespace {
const sfs::path kRepo = sfs::path(NE_TOOLS_DIR) / "..";

std::string quoted(const sfs::path& p) { return "'" + p.string() + "'"; }
}  // namespace

TEST_CASE("config paths: grid --config configs/grid-smoke.json --list from another working directory",
          "[smoke][config]") {
  test::TempDir tmp("ne-config-paths");
  const auto repo = sfs::canonical(kRepo);
  const auto r = test::run_shell("cd " + quoted(tmp.path) + " && " + NE_BINARY + " grid --config " +
                                 quoted(repo / "configs/grid-smoke.json") + " --list --out g");
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Catch::Contains("synth-ctrgcn-symmetric20-ce-seed1"));
  // the cells' run configs (written under --out, which is the working directory's) name the dataset under the root
  const auto cell = ne::json::read_file(tmp / "g" / "grid" / "synth-ctrgcn-symmetric20-ce-seed1.json");
  CHECK(cell["dataset"] == (repo / "data" / "synth-grid-smoke").string());
}

TEST_CASE("config paths: run names a missing dataset with the path tried and both bases", "[smoke][config]") {
  test::TempDir tmp("ne-config-paths");
  const auto base = sfs::canonical(tmp.path);
  sfs::create_directories(base / "proj" / "configs");
  sfs::create_directories(base / "cwd");
  const auto cfg = base / "proj" / "configs" / "r.json";
  ne::json::write_file(cfg, {{"root", ".."}, {"name", "r"}, {"dataset", "data/missing"}, {"out", "runs"}});
  auto r = test::run_shell("cd " + quoted(base / "cwd") + " && " + NE_BINARY + " run --config " + quoted(cfg) +
                           " --list-stages");
  INFO(r.output);
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains("dataset " + (base / "proj/data/missing").string() + " does not exist") &&
                           Catch::Contains("resolve against its \"root\" \"..\" (from its folder " +
                                           (base / "proj/configs").string() + "): " + (base / "proj").string()));
  // without "root": the working directory, said so, and the config's folder named
  ne::json::write_file(cfg, {{"name", "r"}, {"dataset", "data/missing"}, {"out", "runs"}});
  r = test::run_shell("cd " + quoted(base / "cwd") + " && " + NE_BINARY + " run --config " + quoted(cfg) +
                      " --list-stages");
  INFO(r.output);
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains("has no \"root\" key") &&
                           Catch::Contains("working directory " + (base / "cwd").string()) &&
                           Catch::Contains("not its folder " + (base / "proj/configs").string()) &&
                           Catch::Contains("tried " + (base / "cwd/data/missing").string()));
}

TEST_CASE("config paths: a train --config file's paths resolve against its \"root\" (dataset, out, init_from, "
          "method.small_loss_knn)", "[smoke][config]") {
  test::TempDir tmp("ne-config-paths");
  const auto base = sfs::canonical(tmp.path);
  sfs::create_directories(base / "proj" / "configs");
  sfs::create_directories(base / "cwd");
  const auto cfg = base / "proj" / "configs" / "t.json";
  const nlohmann::json body = {{"name", "t"},
                               {"dataset", "data/d"},
                               {"out", "runs"},
                               {"init_from", "enc/encoder.pt"},
                               {"method", {{"name", "coteach"}, {"small_loss_knn", "knn/a.npy"}}}};
  auto with_root = body;
  with_root["root"] = "..";
  ne::json::write_file(cfg, with_root);
  auto dump = [&](const sfs::path& cwd) {
    const auto r = test::run_shell("cd " + quoted(cwd) + " && " + NE_BINARY + " train --config " + quoted(cfg) +
                                   " --dump-config");
    INFO(r.output);
    REQUIRE(r.code == 0);
    return nlohmann::json::parse(r.output);
  };
  auto j = dump(base / "cwd");
  CHECK(j["dataset"] == (base / "proj/data/d").string());
  CHECK(j["out"] == (base / "proj/runs").string());
  CHECK(j["init_from"] == (base / "proj/enc/encoder.pt").string());
  CHECK(j["method"]["small_loss_knn"] == (base / "proj/knn/a.npy").string());
  CHECK_FALSE(j.contains("root"));
  // from the root itself the paths stay as written (the same run directories and identities as before)
  j = dump(base / "proj");
  CHECK(j["dataset"] == "data/d");
  CHECK(j["method"]["small_loss_knn"] == "knn/a.npy");
  // without "root": the working directory, as before the key existed
  ne::json::write_file(cfg, body);
  j = dump(base / "cwd");
  CHECK(j["dataset"] == "data/d");
  CHECK(j["init_from"] == "enc/encoder.pt");
}

TEST_CASE("run --list-stages before the first run (a fresh clone: the synthetic dataset not made yet) lists every "
          "stage as to run and makes nothing", "[smoke][config]") {
  test::TempDir tmp("ne-config-paths");
  auto j = ne::json::read_file(kRepo / "configs" / "demo.json");
  j.erase("root");
  j["dataset"] = (tmp / "data" / "synth-new").string();
  j["out"] = (tmp / "runs").string();
  const auto cfg = tmp / "demo-copy.json";
  ne::json::write_file(cfg, j);
  const auto r = test::run_shell(std::string(NE_BINARY) + " run --config " + quoted(cfg) + " --list-stages");
  INFO(r.output);
  REQUIRE(r.code == 0);
  for (const char* stage : {"ce-joint", "coteach-joint", "coteach-bone", "coteach-motion", "select", "moe"})
    CHECK_THAT(test::stage_line(r.output, stage),
               Catch::Contains("to run: not run yet (the first run generates the dataset " +
                               (tmp / "data" / "synth-new").string()));
  CHECK_FALSE(sfs::exists(tmp / "data"));
  CHECK_FALSE(sfs::exists(tmp / "runs"));
}

TEST_CASE("config paths: a derived config (\"extends\") reads as its base with its keys merged, in run and train",
          "[smoke][config]") {
  test::TempDir tmp("ne-config-paths");
  const auto base = sfs::canonical(tmp.path);
  const auto repo = sfs::canonical(kRepo);
  auto dump = [&](const std::string& sub, const sfs::path& cfg) {
    const auto r = test::run_shell("cd " + quoted(base) + " && " + NE_BINARY + " " + sub + " --config " + quoted(cfg) +
                                   " --dump-config");
    INFO(r.output);
    REQUIRE(r.code == 0);
    return nlohmann::json::parse(r.output);
  };
  // shipped: the told twin <- the pretrain recipe <- the CPU recipe
  const auto told = dump("run", repo / "configs/nw-ucla-cpu-pretrain-sym50-told.json");
  CHECK_FALSE(told.contains("extends"));
  CHECK(told["name"] == "nw-ucla-cpu-pretrain-sym50-told-seed1");
  CHECK(told["pretrain"]["forget_rate_from_knn"] == false);  // its own
  CHECK_FALSE(told["pretrain"].contains("knn_estimator"));   // removed by null
  CHECK(told["pretrain"]["train"]["epochs"] == 30);          // the pretrain recipe's
  CHECK(told["noise"]["ratio"] == 0.5);                      // the CPU recipe's
  CHECK(told["train"]["model"]["base_channels"] == 16);
  const auto fid = dump("train", repo / "configs/nw-ucla-ce-30ep.json");  // a training config
  CHECK(fid["epochs"] == 30);
  CHECK(fid["optim"]["lr"] == 0.1);  // the base's
  CHECK(fid["data"]["repeat"] == 1);
  // the base's relative paths resolve against the extending file's root, from any working directory
  sfs::create_directories(base / "proj" / "configs");
  sfs::create_directories(base / "cwd");
  ne::json::write_file(base / "proj/configs/b.json", {{"name", "b"}, {"dataset", "data/missing"}, {"out", "runs"}});
  const auto child = base / "proj/configs/c.json";
  ne::json::write_file(child, {{"root", ".."}, {"extends", "configs/b.json"}, {"name", "c"}});
  const auto r = test::run_shell("cd " + quoted(base / "cwd") + " && " + NE_BINARY + " run --config " + quoted(child) +
                                 " --list-stages");
  INFO(r.output);
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains("dataset " + (base / "proj/data/missing").string() + " does not exist"));
}
