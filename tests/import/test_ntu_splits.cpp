// NTU statistics files and the official benchmark splits.
#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>

#include "common/error.h"
#include "data/importers/ntu_stats.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;

namespace {
imp::NtuEntry entry(int setup, int camera, int performer, int action) {
  imp::NtuEntry e;
  e.name = fmt::format("S{:03d}C{:03d}P{:03d}R001A{:03d}", setup, camera, performer, action);
  REQUIRE(imp::parse_ntu_name(e.name, e.id));
  e.label = action - 1;
  return e;
}
}  // namespace

TEST_CASE("NTU names parse into setup, camera, performer, replication, action", "[unit][ntu][split]") {
  imp::NtuName n;
  REQUIRE(imp::parse_ntu_name("S017C003P020R002A058", n));
  REQUIRE((n.setup == 17 && n.camera == 3 && n.performer == 20 && n.replication == 2 && n.action == 58));
  REQUIRE_FALSE(imp::parse_ntu_name("S017C003P020R002A05", n));
  REQUIRE_FALSE(imp::parse_ntu_name("S017C003P020R002A058x", n));
}

TEST_CASE("split assignment by subject and camera, in the official group order", "[unit][ntu][split]") {
  // performers 3 (test), 1 (train), 2 (train), 1; cameras 1, 2, 3, 3
  std::vector<imp::NtuEntry> e = {entry(1, 1, 3, 1), entry(1, 2, 1, 2), entry(1, 3, 2, 3), entry(1, 3, 1, 4)};
  auto xs = imp::ntu_split(e, "xsub", false);
  REQUIRE(xs.train == std::vector<int>{1, 3, 2});  // subject 1's samples, then subject 2's
  REQUIRE(xs.test == std::vector<int>{0});
  auto xv = imp::ntu_split(e, "xview", false);
  REQUIRE(xv.train == std::vector<int>{1, 2, 3});  // camera 2, then camera 3
  REQUIRE(xv.test == std::vector<int>{0});
  REQUIRE_THROWS_AS(imp::ntu_split(e, "xset", false), ConfigError);
  // NTU-120: subject 45 trains, 41 tests; X-Set: even setups train.
  std::vector<imp::NtuEntry> f = {entry(18, 1, 45, 61), entry(19, 1, 41, 100), entry(2, 2, 1, 1)};
  auto s120 = imp::ntu_split(f, "xsub", true);
  REQUIRE(s120.train == std::vector<int>{2, 0});
  REQUIRE(s120.test == std::vector<int>{1});
  auto xset = imp::ntu_split(f, "xset", true);
  REQUIRE(xset.train == std::vector<int>{2, 0});
  REQUIRE(xset.test == std::vector<int>{1});
  REQUIRE_THROWS_AS(imp::ntu_split(f, "xview", true), ConfigError);
}

TEST_CASE("the official NTU-60 statistics give the published split sizes", "[smoke][ntu][split]") {
  if (!test::shared_data_available("ntu-rgbd-60-raw-samples/statistics")) {
    WARN("skipped: " NE_SHARED_DATA "/ntu-rgbd-60-raw-samples/statistics is absent");
    return;
  }
  auto st = imp::load_ntu_stats(std::filesystem::path(NE_SHARED_DATA) / "ntu-rgbd-60-raw-samples/statistics");
  REQUIRE_FALSE(st.ntu120);
  REQUIRE(st.entries.size() == 56578);
  REQUIRE(st.excluded.empty());
  auto xs = imp::ntu_split(st.entries, "xsub", false);
  REQUIRE(xs.train.size() == 40091);
  REQUIRE(xs.test.size() == 16487);
  auto xv = imp::ntu_split(st.entries, "xview", false);
  REQUIRE(xv.train.size() == 37646);
  REQUIRE(xv.test.size() == 18932);
  REQUIRE(imp::ntu_benchmarks(false) == std::vector<std::string>{"xsub", "xview"});
}

TEST_CASE("statistics files: misalignment and disagreement with the names are errors naming file and line",
          "[unit][ntu][split]") {
  test::TempDir d("ntu-stats");
  auto write = [&](const char* f, const std::string& s) { std::ofstream(d / f) << s; };
  write("skes_available_name.txt", "S001C001P001R001A001\nS001C002P003R001A002");
  write("label.txt", "1\n2\n");
  write("performer.txt", "1\n3\n");
  write("camera.txt", "1\n2\n");
  write("setup.txt", "1\n1\n");
  write("replication.txt", "1\n1\n");
  auto st = imp::load_ntu_stats(d.path);
  REQUIRE(st.entries.size() == 2);
  REQUIRE(st.entries[1].label == 1);
  write("camera.txt", "1\n3\n");
  REQUIRE_THROWS_WITH(imp::load_ntu_stats(d.path), Catch::Contains("camera.txt:2:"));
  write("camera.txt", "1\n");
  REQUIRE_THROWS_WITH(imp::load_ntu_stats(d.path), Catch::Contains("camera.txt") && Catch::Contains("1 values"));
  write("camera.txt", "1\nx\n");
  REQUIRE_THROWS_WITH(imp::load_ntu_stats(d.path), Catch::Contains("camera.txt:2:"));
  write("camera.txt", "1\n2\n");
  write("skes_available_name.txt", "S001C001P001R001A001\nS019C002P003R001A002");
  write("setup.txt", "1\n19\n");
  REQUIRE(imp::load_ntu_stats(d.path).ntu120);
}
