// NW-UCLA importer on the real all_sqe files (skips when ../shared/data is absent).
#include <catch2/catch.hpp>

#include <fstream>
#include <map>

#include "common/error.h"
#include "data/dataset.h"
#include "data/importers/nw_ucla.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;

TEST_CASE("NW-UCLA names map to views, subjects and classes", "[unit][ucla]") {
  imp::UclaName n;
  REQUIRE(imp::parse_ucla_name("a12_s09_e04_v03", n));
  REQUIRE((n.action == 12 && n.subject == 9 && n.episode == 4 && n.view == 3));
  REQUIRE_FALSE(imp::parse_ucla_name("a12_s09_e04", n));
  REQUIRE_FALSE(imp::parse_ucla_name("a12_s09_e04_v03x", n));
  REQUIRE(imp::ucla_class_of_action(1) == 1);
  REQUIRE(imp::ucla_class_of_action(8) == 7);
  REQUIRE(imp::ucla_class_of_action(12) == 10);
  REQUIRE(imp::ucla_class_of_action(7) == 0);
}

TEST_CASE("NW-UCLA import: cross-view counts per view and class, the single-frame sequence", "[smoke][ucla]") {
  if (!test::shared_data_available("nw-ucla/all_sqe")) {
    WARN("skipped: " NE_SHARED_DATA "/nw-ucla/all_sqe is absent");
    return;
  }
  test::TempDir d("ucla");
  imp::UclaOptions o;
  o.raw = std::filesystem::path(NE_SHARED_DATA) / "nw-ucla/all_sqe";
  o.out = d / "ucla";
  auto rep = imp::import_nw_ucla(o);
  REQUIRE(rep.skipped.empty());
  data::Dataset ds(o.out);
  const auto& m = ds.meta();
  REQUIRE(m.num_classes == 10);
  REQUIRE(m.joints() == 20);
  REQUIRE(m.persons == 1);
  REQUIRE(m.max_frames == 201);
  REQUIRE(m.layout.name == "ucla20");
  const auto& tr = ds.split("train");
  const auto& te = ds.split("test");
  REQUIRE(tr.size() == 1020);
  REQUIRE(te.size() == 464);

  std::map<int, int> views;
  std::map<std::pair<int, std::string>, int> per_class;
  for (const auto* sp : {&tr, &te})
    for (std::int64_t i = 0; i < sp->size(); ++i) {
      imp::UclaName n;
      REQUIRE(imp::parse_ucla_name(sp->names()[i], n));
      views[n.view]++;
      per_class[{static_cast<int>(sp->labels()[i]), sp->name()}]++;
      REQUIRE(imp::ucla_class_of_action(n.action) - 1 == sp->labels()[i]);
    }
  REQUIRE(views == std::map<int, int>{{1, 516}, {2, 504}, {3, 464}});
  const int want_train[10] = {102, 102, 96, 124, 101, 102, 99, 99, 98, 97};
  const int want_test[10] = {48, 50, 45, 49, 47, 47, 43, 43, 47, 45};
  for (int k = 0; k < 10; ++k) {
    CHECK(per_class[{k, "train"}] == want_train[k]);
    CHECK(per_class[{k, "test"}] == want_test[k]);
  }

  // The one T = 1 sequence: one valid frame, values as in the JSON, zeros after.
  std::int64_t idx = -1;
  for (std::int64_t i = 0; i < te.size(); ++i)
    if (te.names()[i] == "a02_s09_e04_v03") idx = i;
  REQUIRE(idx >= 0);
  REQUIRE(te.frames()[idx] == 1);
  REQUIRE(te.labels()[idx] == 1);
  const float* s = te.sample(idx);  // (C=3, T=201, V=20, M=1)
  auto at = [&](int c, int t, int v) { return s[(c * 201 + t) * 20 + v]; };
  CHECK(at(0, 0, 0) == Approx(-0.599418f));
  CHECK(at(1, 0, 0) == Approx(0.394726f));
  CHECK(at(2, 0, 19) == Approx(3.4592f));
  CHECK(at(0, 1, 0) == 0.f);

  // The data has a second T = 1 sequence (SOURCE.md names only the view-3 one).
  std::int64_t idx2 = -1;
  for (std::int64_t i = 0; i < tr.size(); ++i)
    if (tr.names()[i] == "a02_s09_e04_v02") idx2 = i;
  REQUIRE(idx2 >= 0);
  REQUIRE(tr.frames()[idx2] == 1);

  // First training sample (sorted by name): a01_s01_e00_v01, 44 frames.
  REQUIRE(tr.names()[0] == "a01_s01_e00_v01");
  REQUIRE(tr.frames()[0] == 44);
  const float* s0 = tr.sample(0);
  CHECK(s0[(0 * 201 + 43) * 20 + 19] == Approx(0.0572132f));
  CHECK(s0[(2 * 201 + 43) * 20 + 19] == Approx(2.6159f));
}

TEST_CASE("NW-UCLA import rejects a file whose label disagrees with its name", "[unit][ucla]") {
  test::TempDir d("ucla-bad");
  std::filesystem::create_directories(d / "raw");
  {
    std::ofstream f(d / "raw" / "a01_s01_e00_v01.json");
    f << R"({"file_name": "a01_s01_e00_v01", "skeletons": [[)";
    for (int v = 0; v < 20; ++v) f << (v ? "," : "") << "[0.1, 0.2, 3.0]";
    f << R"(]], "label": 2})";
  }
  imp::UclaOptions o;
  o.raw = d / "raw";
  o.out = d / "out";
  REQUIRE_THROWS_WITH(imp::import_nw_ucla(o), Catch::Contains("a01_s01_e00_v01.json") && Catch::Contains("label 2"));
}
