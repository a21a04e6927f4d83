// Grid configs expand to the right cells; report tables compute mean ± std over seeds from run
// summaries and keep every number's run folders (no binary, no training).
#include <catch2/catch.hpp>

#include <fstream>

#include "common/error.h"
#include "common/json_util.h"
#include "experiments/grid_config.h"
#include "experiments/report_collect.h"
#include "experiments/report_tables.h"
#include "test_util.h"

using namespace ne;
using Json = nlohmann::json;

namespace {

Json small_grid() {
  return Json::parse(R"({
    "name": "g", "run": {"train": {"epochs": 2}, "noise": {"type": "symmetric", "ratio": 0.5, "seed": 9}},
    "datasets": [{"name": "a", "dataset": "data/a"}, {"name": "b", "dataset": "data/b"}],
    "backbones": ["ctrgcn", "stgcn"],
    "methods": ["noiseerasar", "coteach", "ce", "ensemble"],
    "noise": [{"type": "symmetric", "ratio": 0.2}, {"type": "clean"}],
    "seeds": [1, 2]})");
}

}  // namespace

TEST_CASE("grid config: cells are the product of the dimensions, named from their coordinates", "[unit][grid]") {
  auto g = experiments::GridConfig::from_json(small_grid(), "g.json", "out");
  // 2 datasets x 2 backbones x 2 noise x 2 seeds x 2 method groups (coteach, ensemble -> noiseerasar)
  REQUIRE(g.cells.size() == 32);
  REQUIRE(g.cells[0].name == "a-ctrgcn-symmetric20-ce-seed1");
  REQUIRE(g.cells[1].name == "a-ctrgcn-symmetric20-noiseerasar-seed1");  // canonical method order
  REQUIRE(g.cells[2].name == "a-ctrgcn-symmetric20-ce-seed2");
  REQUIRE(g.cells[4].name == "a-ctrgcn-clean-ce-seed1");
  REQUIRE(g.cells[31].name == "b-stgcn-clean-noiseerasar-seed2");
  for (std::size_t i = 0; i < g.cells.size(); ++i) REQUIRE(g.cells[i].index == i);

  const auto& c = g.cells[3].config;  // a, ctrgcn, sym 20, seed 2, noiseerasar
  REQUIRE(c["name"] == "a-ctrgcn-symmetric20-noiseerasar-seed2");
  REQUIRE(c["out"] == "out");
  REQUIRE(c["dataset"] == "data/a");
  REQUIRE(c["train"]["epochs"] == 2);  // from the run patch
  REQUIRE(c["train"]["seed"] == 2);
  REQUIRE(c["train"]["model"]["backbone"] == "ctrgcn");
  REQUIRE(c["noise"]["ratio"] == 0.2);  // the grid's setting over the base's
  REQUIRE(c["noise"]["seed"] == 2);     // noise follows the seed
  REQUIRE(c["methods"] == Json::array({"noiseerasar"}));
  REQUIRE_FALSE(g.cells[4].config.contains("noise"));  // clean: no noise section
  REQUIRE(g.cells[16].config["dataset"] == "data/b");
  REQUIRE(g.cells[8].config["train"]["model"]["backbone"] == "stgcn");
}

TEST_CASE("grid config: mistakes are errors naming the file and the key", "[unit][grid]") {
  auto bad = [](const std::function<void(Json&)>& edit) {
    Json j = small_grid();
    edit(j);
    try {
      experiments::GridConfig::from_json(j, "g.json", "out");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  REQUIRE_THAT(bad([](Json& j) { j["methods"] = {"ce", "mixup"}; }),
               Catch::Contains("g.json") && Catch::Contains("unknown grid method 'mixup'"));
  REQUIRE_THAT(bad([](Json& j) { j["noise"][0]["ratio"] = 1.5; }), Catch::Contains("must be in [0, 1)"));
  REQUIRE_THAT(bad([](Json& j) { j["noise"] = Json::array(); }), Catch::Contains("\"noise\" must be a non-empty list"));
  REQUIRE_THAT(bad([](Json& j) { j["seed"] = {1}; }), Catch::Contains("unknown key 'seed'") && Catch::Contains("seeds"));
  REQUIRE_THAT(bad([](Json& j) { j["datasets"][1]["name"] = "a"; }), Catch::Contains("'a' appears twice"));
  REQUIRE_THAT(bad([](Json& j) { j["datasets"][0]["name"] = "a/b"; }), Catch::Contains("must use only letters"));
  REQUIRE_THAT(bad([](Json& j) { j["base"] = "/nonexistent/run.json"; }), Catch::Contains("does not exist"));
  // hostile numbers and sizes (found by fuzzing): an out-of-range seed, a million cells
  REQUIRE_THAT(bad([](Json& j) { j["seeds"] = {1.1e84}; }), Catch::Contains("\"seeds\" has a wrong entry"));
  REQUIRE_THAT(bad([](Json& j) { j["seeds"] = {-3}; }), Catch::Contains("\"seeds\" has a wrong entry"));
  REQUIRE_THAT(bad([](Json& j) {
                 j["seeds"] = Json::array();
                 for (int s = 1; s <= 20000; ++s) j["seeds"].push_back(s);
               }),
               Catch::Contains("the grid has 320000 cells") && Catch::Contains("at most 10000 "));
}

namespace {

void write_run(const std::filesystem::path& dir, std::uint64_t seed, double ratio, double ce, double ne_best, double ne_last) {
  std::filesystem::create_directories(dir);
  Json s = {{"dataset", "synth-xsub"},
            {"noise", {{"type", "symmetric"}, {"ratio", ratio}, {"labels", "x"}}},
            {"coords",
             {{"dataset", "toy"}, {"backbone", "ctrgcn"}, {"seed", seed}, {"noise_type", "symmetric"}, {"ratio", ratio},
              {"methods", {"ce", "noiseerasar"}}}},
            {"rows",
             {{{"method", "ce"}, {"modality", "joint"}, {"selected", "best-val"}, {"top1", ce}, {"top5", 1.0}},
              {{"method", "ce"}, {"modality", "joint"}, {"selected", "last"}, {"top1", ce - 0.1}, {"top5", 1.0}},
              {{"method", "coteach"}, {"modality", "bone"}, {"selected", "last"}, {"top1", 0.3}, {"top5", 1.0}},
              {{"method", "noiseerasar"}, {"modality", "joint+bone+motion"}, {"selected", "best-val"}, {"top1", ne_best},
               {"top5", 1.0}},
              {{"method", "noiseerasar"}, {"modality", "joint+bone+motion"}, {"selected", "last"}, {"top1", ne_last},
               {"top5", 1.0}}}},
            {"wall_s", {{"ce-joint", 60.0}}}};
  ne::json::write_file(dir / "summary.json", s);
}

const experiments::Table& find_table(const std::vector<experiments::Table>& ts, const std::string& id) {
  for (const auto& t : ts)
    if (t.id == id) return t;
  FAIL("no table " << id);
  return ts.front();
}

std::size_t index_of(const std::vector<std::string>& v, const std::string& x) {
  auto it = std::find(v.begin(), v.end(), x);
  REQUIRE(it != v.end());
  return it - v.begin();
}

}  // namespace

TEST_CASE("grid config: a base path the file system refuses is a ConfigError, not a filesystem_error", "[unit][grid]") {
  // found by the grid_config fuzz target (corpus/grid_config/regress-base-name-too-long.json)
  auto j = small_grid();
  j["base"] = std::string(5000, 'x') + ".json";
  REQUIRE_THROWS_AS(experiments::GridConfig::from_json(j, "g.json", "out"), ConfigError);
  REQUIRE_THROWS_WITH(experiments::GridConfig::from_json(j, "g.json", "out"),
                      Catch::Contains("g.json: base run config") && Catch::Contains("File name too long"));
  REQUIRE_THROWS_WITH(experiments::GridConfig::load(std::string(5000, 'y'), "out"),
                      Catch::Contains("does not exist") && Catch::Contains("File name too long"));
}

TEST_CASE("report tables: mean and sample std over seeds, the chosen checkpoint, the run folders", "[unit][report]") {
  test::TempDir tmp("ne-report");
  write_run(tmp / "r-s1", 1, 0.5, 0.60, 0.70, 0.72);
  write_run(tmp / "r-s2", 2, 0.5, 0.64, 0.74, 0.70);
  write_run(tmp / "r-s3", 3, 0.5, 0.62, 0.78, 0.71);
  write_run(tmp / "q-s1", 1, 0.8, 0.20, 0.30, 0.25);
  const auto runs = experiments::collect_runs(tmp.path);
  REQUIRE(runs.size() == 4);
  REQUIRE(runs[0].rel == "q-s1");  // sorted by folder

  auto tables = experiments::build_tables(runs, "best-val");
  const auto& t1 = find_table(tables, "table1-toy");
  REQUIRE(t1.columns == std::vector<std::string>{"symmetric 50%", "symmetric 80%"});
  const auto ce = index_of(t1.rows, "ce"), ne = index_of(t1.rows, "noiseerasar");
  REQUIRE(t1.cells[ce][0]->n == 3);
  REQUIRE(t1.cells[ce][0]->mean == Approx(62.0));
  REQUIRE(t1.cells[ce][0]->sd == Approx(2.0));  // sample std of 60, 64, 62
  REQUIRE(t1.cells[ne][0]->mean == Approx(74.0));
  REQUIRE(t1.cells[ne][0]->sd == Approx(4.0));
  REQUIRE(t1.cells[ne][1]->n == 1);
  REQUIRE(t1.cells[ne][1]->runs == std::vector<std::string>{"q-s1"});
  REQUIRE(t1.cells[ne][0]->runs == std::vector<std::string>{"r-s1", "r-s2", "r-s3"});
  REQUIRE(t1.rules[ne] == "best-val");
  const auto md = experiments::table_markdown(t1);
  REQUIRE_THAT(md, Catch::Contains("| noiseerasar | best-val | **74.00 ± 4.00** | **30.00** |"));
  REQUIRE_THAT(md, Catch::Contains("| ce | best-val | 62.00 ± 2.00 | 20.00 |"));
  REQUIRE_THAT(experiments::table_latex(t1), Catch::Contains("\\textbf{74.00 $\\pm$ 4.00}"));
  REQUIRE_THAT(experiments::sources_csv(tables), Catch::Contains("table1-toy,noiseerasar,symmetric 50%,74.0000,4.0000,3,1 2 3,r-s1 r-s2 r-s3"));
  const auto& t2 = find_table(tables, "table2-toy");  // the highest ratio
  REQUIRE(t2.title.find("symmetric 80%") != std::string::npos);
  REQUIRE(t2.cells[0][index_of(t2.columns, "noiseerasar")]->mean == Approx(30.0));
  const auto& t3 = find_table(tables, "table3-toy");
  REQUIRE(t3.cells[index_of(t3.rows, "coteach-bone")][0]->mean == Approx(30.0));
  REQUIRE(t3.rules[index_of(t3.rows, "coteach-bone")] == "last");  // its only row, its own rule stated

  auto last = experiments::build_tables(runs, "last");
  const auto& l1 = find_table(last, "table1-toy");
  REQUIRE(l1.cells[index_of(l1.rows, "noiseerasar")][0]->mean == Approx(71.0));
  REQUIRE(l1.rules[index_of(l1.rows, "noiseerasar")] == "last");
}

TEST_CASE("report: a run asked only for npc does not report its dependency ce row", "[unit][report]") {
  test::TempDir tmp("ne-report");
  write_run(tmp / "r", 1, 0.5, 0.60, 0.70, 0.72);
  auto s = ne::json::read_file(tmp / "r" / "summary.json");
  s["coords"]["methods"] = {"noiseerasar"};
  ne::json::write_file(tmp / "r" / "summary.json", s);
  const auto runs = experiments::collect_runs(tmp.path);
  for (const auto& rec : runs[0].records) REQUIRE(rec.method != "ce");
  REQUIRE_THROWS_WITH(experiments::collect_runs(tmp / "missing"), Catch::Contains("does not exist"));
  std::filesystem::create_directories(tmp / "bad");
  std::ofstream(tmp / "bad" / "summary.json") << R"({"rows": [{"method": "ce"}], "noise": {}})";
  REQUIRE_THROWS_WITH(experiments::collect_runs(tmp.path), Catch::Contains("bad/summary.json"));
}

TEST_CASE("grid config: its paths and its base's resolve against each file's \"root\", from any working directory",
          "[unit][grid]") {
  test::TempDir tmp("ne-grid-root");
  const auto proj = std::filesystem::canonical(tmp.path) / "proj", elsewhere = std::filesystem::canonical(tmp.path) / "cwd";
  std::filesystem::create_directories(proj / "configs");
  std::filesystem::create_directories(elsewhere);
  ne::json::write_file(proj / "configs" / "base.json",
                       {{"root", ".."}, {"dataset", "data/base-set"}, {"out", "runs"}, {"train", {{"epochs", 2}}}});
  Json g = small_grid();
  g["root"] = "..";
  g["base"] = "configs/base.json";
  ne::json::write_file(proj / "configs" / "g.json", g);
  test::InDir in(elsewhere);
  const auto grid = experiments::GridConfig::load(proj / "configs" / "g.json", "out");
  REQUIRE(grid.cells.size() == 2 * 2 * 2 * 2 * 2);
  CHECK(grid.cells[0].config["dataset"] == (proj / "data/a").string());  // the grid's own "datasets"
  CHECK(grid.cells[0].config["out"] == "out");                            // the command line's: the working directory
  CHECK_FALSE(grid.cells[0].config.contains("root"));
  g.erase("datasets");  // the base's dataset, against the base's root
  ne::json::write_file(proj / "configs" / "g.json", g);
  CHECK(experiments::GridConfig::load(proj / "configs" / "g.json", "out").cells[0].config["dataset"] ==
        (proj / "data/base-set").string());

  // the error names the path as written, the path tried and both bases
  g["base"] = "configs/missing.json";
  ne::json::write_file(proj / "configs" / "g.json", g);
  REQUIRE_THROWS_WITH(experiments::GridConfig::load(proj / "configs" / "g.json", "out"),
                      Catch::Contains("base run config configs/missing.json does not exist") &&
                          Catch::Contains("resolve against its \"root\" \"..\" (from its folder " + (proj / "configs").string()) &&
                          Catch::Contains("tried " + (proj / "configs/missing.json").string()));
  g.erase("root");  // without a root: the working directory, and the message says so
  ne::json::write_file(proj / "configs" / "g.json", g);
  REQUIRE_THROWS_WITH(experiments::GridConfig::load(proj / "configs" / "g.json", "out"),
                      Catch::Contains("has no \"root\" key") && Catch::Contains("working directory " + elsewhere.string()) &&
                          Catch::Contains("tried " + (elsewhere / "configs/missing.json").string()));
}

TEST_CASE("grid config: a grid and its base run config may each extend another (\"extends\")", "[unit][grid]") {
  test::TempDir tmp("ne-grid-extends");
  const auto proj = std::filesystem::canonical(tmp.path) / "proj";
  std::filesystem::create_directories(proj / "configs");
  ne::json::write_file(proj / "configs" / "recipe.json",
                       {{"root", ".."}, {"dataset", "data/base-set"}, {"train", {{"epochs", 2}, {"batch_size", 8}}}});
  ne::json::write_file(proj / "configs" / "base.json",
                       {{"root", ".."}, {"extends", "configs/recipe.json"}, {"train", {{"epochs", 5}}}});
  Json parent = small_grid();
  parent["root"] = "..";
  parent["base"] = "configs/base.json";
  parent.erase("datasets");  // the base's dataset
  ne::json::write_file(proj / "configs" / "parent.json", parent);
  ne::json::write_file(proj / "configs" / "g.json",
                       {{"root", ".."}, {"extends", "configs/parent.json"}, {"seeds", {3}}, {"backbones", {"ctrgcn"}}});
  const auto grid = experiments::GridConfig::load(proj / "configs" / "g.json", "out");
  REQUIRE(grid.cells.size() == 1 * 1 * 2 * 2);  // one dataset (the base's), one backbone, two noise, two method groups
  CHECK(grid.cells[0].name.find("-seed3") != std::string::npos);
  const auto& c = grid.cells[0].config;
  CHECK(c["dataset"] == (proj / "data/base-set").string());  // the recipe's, resolved against its extender's root
  CHECK(c["train"]["batch_size"] == 8);                     // the recipe's
}

TEST_CASE("grid config: configs/grid-smoke.json loads from another working directory", "[unit][grid]") {
  // the repository: the folder above NE_TEST_DATA that holds configs/ (tests/data here, tests/import/data in
  // the sanitized build)
  auto repo = std::filesystem::canonical(NE_TEST_DATA);
  while (!std::filesystem::exists(repo / "configs" / "grid-smoke.json") && repo.has_relative_path()) repo = repo.parent_path();
  test::TempDir tmp("ne-grid-smoke-cwd");
  test::InDir in(tmp.path);
  const auto g = experiments::GridConfig::load(repo / "configs" / "grid-smoke.json", "out");
  REQUIRE(g.cells.size() == 4);
  CHECK(g.cells[0].config["dataset"] == (repo / "data" / "synth-grid-smoke").string());
  CHECK(g.cells[0].config["train"]["epochs"] == 6);  // its "run" patch over configs/demo.json
}
