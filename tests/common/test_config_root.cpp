// Paths inside a config resolve against its "root" (a folder relative to the config file's
// folder), or without one against the working directory (common/config_root.h).
#include <catch2/catch.hpp>

#include "common/config_root.h"
#include "common/error.h"
#include "test_util.h"

using namespace ne;
using Json = nlohmann::json;
namespace sfs = std::filesystem;

namespace {

// tmp/proj/configs/c.json (not written: only its folder matters) and an unrelated tmp/elsewhere.
struct RootTree {
  test::TempDir tmp{"ne-config-root"};
  sfs::path proj = sfs::canonical(tmp.path) / "proj", elsewhere = sfs::canonical(tmp.path) / "elsewhere";
  sfs::path file = proj / "configs" / "c.json";
  RootTree() {
    sfs::create_directories(proj / "configs");
    sfs::create_directories(elsewhere);
  }
};

}  // namespace

TEST_CASE("config root: a relative path resolves against the config's \"root\", from any working directory",
          "[unit][config]") {
  RootTree t;
  test::InDir in(t.elsewhere);
  Json j = {{"root", ".."}, {"dataset", "data/d"}, {"out", "/abs/runs"}, {"pretrain", {{"train", {{"dataset", "data/e"}}}}},
            {"train", {{"init_from", 3}}}};
  const auto root = ConfigRoot::take(j, t.file);
  CHECK_FALSE(j.contains("root"));  // taken out: the run config's parser never sees it
  root.resolve_keys(j, run_config_path_keys());
  CHECK(j["dataset"] == (t.proj / "data/d").string());
  CHECK(j["pretrain"]["train"]["dataset"] == (t.proj / "data/e").string());
  CHECK(j["out"] == "/abs/runs");     // absolute: as written
  CHECK(j["train"]["init_from"] == 3);  // not a string: left for the parser to refuse
  CHECK(root.resolve("") == "");
  CHECK_THAT(root.explain("data/missing"),
             Catch::Contains("resolve against its \"root\" \"..\"") && Catch::Contains(t.proj.string()) &&
                 Catch::Contains("from its folder " + (t.proj / "configs").string()) &&
                 Catch::Contains("tried " + (t.proj / "data/missing").string()));
}

TEST_CASE("config root: from the root itself paths stay as written, without a root the working directory is the base",
          "[unit][config]") {
  RootTree t;
  {
    test::InDir in(t.proj);  // the repository's case: configs/*.json with "root": ".." run from the root
    Json j = {{"root", ".."}};
    CHECK(ConfigRoot::take(j, t.file).resolve("data/d") == "data/d");
    Json k = {{"root", "../"}};  // a trailing separator names the same folder
    CHECK(ConfigRoot::take(k, t.file).resolve("data/d") == "data/d");
  }
  test::InDir in(t.elsewhere);
  Json j = {{"dataset", "data/d"}};
  const auto root = ConfigRoot::take(j, t.file);
  CHECK(root.resolve("data/d") == "data/d");
  CHECK_THAT(root.explain("data/d"),
             Catch::Contains("has no \"root\" key") && Catch::Contains("working directory " + t.elsewhere.string()) &&
                 Catch::Contains("not its folder " + (t.proj / "configs").string()) &&
                 Catch::Contains("tried " + (t.elsewhere / "data/d").string()));
  Json none = Json::object();
  CHECK_THAT(ConfigRoot::take(none, "").explain("x"), Catch::Contains("the working directory " + t.elsewhere.string()));
}

TEST_CASE("config root: a \"root\" that is no folder, or not a string, is a ConfigError naming it", "[unit][config]") {
  RootTree t;
  test::InDir in(t.elsewhere);
  Json j = {{"root", "../nope"}};
  REQUIRE_THROWS_WITH(ConfigRoot::take(j, t.file),
                      Catch::Contains(t.file.string() + ": \"root\" \"../nope\" is not a folder") &&
                          Catch::Contains((t.proj / "nope").string()) && Catch::Contains((t.proj / "configs").string()));
  Json k = {{"root", 1}};
  REQUIRE_THROWS_AS(ConfigRoot::take(k, t.file), ConfigError);
}
