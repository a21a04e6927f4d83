// The generic manifest + CSV format: round trip through `prepare generic` and its errors.
#include <catch2/catch.hpp>

#include <fstream>

#include "common/error.h"
#include "data/dataset.h"
#include "data/importers/generic.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;
namespace sfs = std::filesystem;

namespace {
const sfs::path kGeneric = sfs::path(__FILE__).parent_path() / "data" / "generic";
}

TEST_CASE("generic format: the committed example imports with its graph, splits and values", "[smoke][generic]") {
  test::TempDir d("generic");
  auto r = test::run_cli("prepare generic --manifest " + (kGeneric / "manifest.json").string() + " --out " +
                         (d / "toy").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  data::Dataset ds(d / "toy");
  const auto& m = ds.meta();
  REQUIRE(m.name == "toy");
  REQUIRE(m.num_classes == 2);
  REQUIRE(m.class_names[1] == "clap");
  REQUIRE(m.joints() == 5);
  REQUIRE(m.layout.center == 1);  // 1-based 2 in the manifest
  REQUIRE(m.layout.inward.size() == 4);
  REQUIRE(m.layout.inward[0] == std::pair<int, int>{0, 1});
  REQUIRE(m.max_frames == 4);  // the longest sequence
  const auto& tr = ds.split("train");
  const auto& te = ds.split("test");
  REQUIRE(tr.size() == 2);
  REQUIRE(te.size() == 1);
  // sorted by name within the split, whatever the manifest order
  REQUIRE(tr.names() == std::vector<std::string>{"s1_clap", "s1_wave"});
  REQUIRE(tr.labels() == std::vector<std::int64_t>{1, 0});
  REQUIRE(tr.frames() == std::vector<std::int32_t>{2, 3});
  const int T = 4, V = 5;
  auto at = [&](const float* s, int c, int t, int v) { return s[(c * T + t) * V + v]; };
  REQUIRE(at(tr.sample(1), 1, 2, 4) == 1.9f);   // right hand y, frame 3, s1_wave
  REQUIRE(at(tr.sample(0), 0, 1, 3) == -0.05f);  // blank-separated file
  REQUIRE(at(tr.sample(0), 0, 2, 3) == 0.f);     // padding
  REQUIRE(at(te.sample(0), 2, 3, 0) == 2.5f);
  REQUIRE(sfs::exists(d / "toy" / "train_samples.tsv"));
}

TEST_CASE("generic format: explicit splits, bad values and bad manifests are errors naming the file", "[unit][generic]") {
  test::TempDir d("generic2");
  sfs::create_directories(d / "seq");
  std::ofstream(d / "seq" / "a.csv") << "1 2\n3 4\n";
  std::ofstream(d / "seq" / "b.csv") << "1 2\n3 x\n";
  auto manifest = [&](const std::string& samples) {
    std::ofstream(d / "m.json") << R"({"name": "two", "num_classes": 2, "channels": 2, "persons": 1,
      "skeleton": {"num_joints": 1, "center": 0, "index_base": 0, "inward_edges": []}, "samples": [)" << samples << "]}";
  };
  manifest(R"({"file": "seq/a.csv", "label": 1, "split": "val"})");
  imp::GenericOptions o{d / "m.json", d / "out", false, false};
  imp::import_generic(o);
  data::Dataset ds(d / "out");
  REQUIRE(ds.split("val").size() == 1);
  REQUIRE(ds.split("val").names()[0] == "a");
  REQUIRE(ds.split("val").sample(0)[1] == 3.f);  // (C=2, T=2, V=1, M=1): channel 0, frame 1
  manifest(R"({"file": "seq/a.csv", "label": 1, "split": "val"}, {"file": "seq/b.csv", "label": 0, "split": "val"})");
  o.out = d / "out2";
  REQUIRE_THROWS_WITH(imp::import_generic(o), Catch::Contains("b.csv:2:") && Catch::Contains("bad number 'x'"));
  // nothing half-written: no output folder and no temporary left beside it
  REQUIRE(!sfs::exists(d / "out2"));
  for (const auto& e : sfs::directory_iterator(d.path))
    REQUIRE(e.path().filename().string().find(".tmp-") == std::string::npos);
  o.skip_bad = true;
  auto rep = imp::import_generic(o);
  REQUIRE(rep.skipped.size() == 1);
  manifest(R"({"file": "seq/a.csv", "label": 5, "split": "val"})");
  o.out = d / "out3";
  REQUIRE_THROWS_WITH(imp::import_generic(o), Catch::Contains("samples[0]") && Catch::Contains("label 5"));
  manifest(R"({"file": "seq/a.csv", "label": 1})");
  REQUIRE_THROWS_WITH(imp::import_generic(o), Catch::Contains("no 'split'"));
}
