// A config's "extends": the base config with the extending file's keys merged over it
// (common/config_extends.h).
#include <fstream>

#include <catch2/catch.hpp>

#include "common/config_extends.h"
#include "common/error.h"
#include "test_util.h"

using namespace ne;
using Json = nlohmann::json;
namespace sfs = std::filesystem;

// Catch2 v2 has no matcher on an exception's type and message together.
#define CHECK_ERROR(expr, type, matcher) \
  CHECK_THROWS_AS(expr, type);           \
  CHECK_THROWS_WITH(expr, matcher)

namespace {

struct Tree {
  test::TempDir tmp{"ne-config-extends"};
  sfs::path proj = sfs::canonical(tmp.path) / "proj", elsewhere = sfs::canonical(tmp.path) / "elsewhere";
  Tree() {
    sfs::create_directories(proj / "configs");
    sfs::create_directories(elsewhere);
  }
  sfs::path write(const std::string& name, const Json& j) const {
    const auto p = proj / "configs" / name;
    std::ofstream(p) << j.dump(2);
    return p;
  }
};

const Json kBase = {{"root", ".."},
                    {"name", "base"},
                    {"dataset", "data/nw-ucla"},
                    {"noise", {{"kind", "symmetric"}, {"ratio", 0.5}}},
                    {"methods", {"ce", "sop", "noiseerasar"}},
                    {"pretrain", {{"forget_rate_from_knn", true}, {"knn_estimator", "cooccurrence"}}}};

}  // namespace

TEST_CASE("config extends: the extending file's keys merge over the base's, objects key by key", "[unit][config]") {
  Tree t;
  t.write("base.json", kBase);
  const auto child =
      t.write("child.json", {{"root", ".."},
                             {"extends", "configs/base.json"},
                             {"name", "child"},
                             {"noise", {{"ratio", 0.2}}},
                             {"methods", {"ce"}},
                             {"pretrain", {{"forget_rate_from_knn", false}, {"knn_estimator", nullptr}}}});
  test::InDir in(t.elsewhere);  // "extends" resolves against the root, not the working directory
  const Json j = read_config(child);
  CHECK_FALSE(j.contains("extends"));
  CHECK(j["root"] == "..");               // the extending file's
  CHECK(j["name"] == "child");            // replaced
  CHECK(j["dataset"] == "data/nw-ucla");  // inherited as written (resolved later, against this file's root)
  CHECK(j["noise"] == Json({{"kind", "symmetric"}, {"ratio", 0.2}}));  // merged key by key
  CHECK(j["methods"] == Json({"ce"}));                                 // an array replaces, never concatenates
  CHECK(j["pretrain"] == Json({{"forget_rate_from_knn", false}}));     // null removes the key
  // a chain: grandchild -> child -> base
  const auto grand =
      t.write("grand.json", {{"root", ".."}, {"extends", "configs/child.json"}, {"noise", {{"ratio", 0.8}}}});
  const Json g = read_config(grand);
  CHECK(g["name"] == "child");
  CHECK(g["noise"]["ratio"] == 0.8);
  CHECK(g["noise"]["kind"] == "symmetric");
  CHECK(g["methods"] == Json({"ce"}));
  // a file without the key reads unchanged, its root kept
  CHECK(read_config(t.proj / "configs" / "base.json") == kBase);
}

TEST_CASE("config extends: the base's root is dropped for the extending file's", "[unit][config]") {
  Tree t;
  t.write("base.json", kBase);
  // no "root" here: its paths (inherited ones included) resolve against the working directory
  const auto child = t.write("child.json", {{"extends", (t.proj / "configs" / "base.json").string()}});
  test::InDir in(t.elsewhere);
  const Json j = read_config(child);
  CHECK_FALSE(j.contains("root"));
  CHECK(j["dataset"] == "data/nw-ucla");
}

TEST_CASE("config extends: a missing base, a wrong type, a cycle and a deep chain are refused naming the files",
          "[unit][config]") {
  Tree t;
  test::InDir in(t.elsewhere);
  const auto missing = t.write("missing.json", {{"root", ".."}, {"extends", "configs/nope.json"}});
  CHECK_ERROR(read_config(missing), ConfigError,
              Catch::Contains(missing.string()) && Catch::Contains("configs/nope.json") &&
                  Catch::Contains("does not exist") &&
                  Catch::Contains("tried " + (t.proj / "configs/nope.json").string()));
  const auto number = t.write("number.json", {{"extends", 3}});
  CHECK_ERROR(read_config(number), ConfigError,
              Catch::Contains(number.string()) && Catch::Contains("a string") && Catch::Contains("got 3"));
  t.write("array.json", Json::array({1, 2}));
  const auto to_array = t.write("to-array.json", {{"root", ".."}, {"extends", "configs/array.json"}});
  CHECK_ERROR(read_config(to_array), ConfigError, Catch::Contains("is not a JSON object"));
  const auto a = t.write("a.json", {{"root", ".."}, {"extends", "configs/b.json"}});
  t.write("b.json", {{"root", ".."}, {"extends", "./configs/../configs/a.json"}});  // the same file, spelt otherwise
  CHECK_ERROR(read_config(a), ConfigError,
              Catch::Contains("cycle") && Catch::Contains("a.json -> ") && Catch::Contains("b.json -> "));
  for (int i = 0; i <= kMaxExtendsDepth; ++i)
    t.write(fmt::format("d{}.json", i),
            i == kMaxExtendsDepth ? Json{{"name", "end"}}
                                  : Json{{"root", ".."}, {"extends", fmt::format("configs/d{}.json", i + 1)}});
  CHECK_ERROR(read_config(t.proj / "configs" / "d0.json"), ConfigError, Catch::Contains("deeper than 16"));
  CHECK(read_config(t.proj / "configs" / "d1.json")["name"] == "end");  // 16 files: allowed
  std::ofstream(t.proj / "configs" / "broken.json") << "{\"name\": ";
  const auto to_broken = t.write("to-broken.json", {{"root", ".."}, {"extends", "configs/broken.json"}});
  CHECK_ERROR(read_config(to_broken), DataError, Catch::Contains("broken.json") && Catch::Contains("invalid JSON"));
}
