// prepare pyskl: the annotation pickles of tests/import/data/pyskl (written by Python's pickle and
// numpy, tools/make_pyskl_fixtures.py) import bit-exact to the arrays that script computes from the
// documented rules; hostile files are errors naming the file and the sample.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <map>

#include "common/error.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "data/importers/pyskl.h"
#include "import/pose_test_util.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;
namespace stdfs = std::filesystem;

namespace {

const stdfs::path kDir = stdfs::path(__FILE__).parent_path() / "data" / "pyskl";

imp::PysklOptions pyskl_options(const std::string& file, const stdfs::path& out, std::vector<std::string> splits) {
  imp::PysklOptions o;
  o.ann = kDir / file;
  o.out = out;
  o.splits = std::move(splits);
  return o;
}

void require_same(const stdfs::path& got, const stdfs::path& want) {
  std::vector<std::int64_t> gs, ws;
  const auto g = npy::load<float>(got, &gs);
  const auto w = npy::load<float>(want, &ws);
  REQUIRE(gs == ws);
  REQUIRE(g == w);  // bit for bit
}

std::string error_of(const imp::PysklOptions& o) {
  return test::data_error([&] { imp::import_pyskl(o); });
}

}  // namespace

TEST_CASE("pyskl 3D NTU pickle (protocol 2) imports bit-exact with splits by name", "[unit][pyskl]") {
  test::TempDir d("pyskl");
  auto rep = imp::import_pyskl(pyskl_options("ntu3d_p2.pkl", d / "ntu", {"xsub_train", "xsub_val"}));
  REQUIRE(rep.datasets.size() == 1);
  REQUIRE(rep.datasets[0].splits == std::vector<std::pair<std::string, std::int64_t>>{{"train", 2}, {"test", 1}});
  data::Dataset ds(d / "ntu");
  REQUIRE(ds.meta().layout.name == "ntu25");
  REQUIRE(ds.meta().channels == 3);
  REQUIRE(ds.meta().persons == 2);
  REQUIRE(ds.meta().max_frames == 7);
  REQUIRE(ds.meta().num_classes == 3);  // the largest label + 1 (one label is an np.int64 scalar)
  require_same(d / "ntu/train_data.npy", kDir / "ntu3d_expected_train.npy");
  require_same(d / "ntu/test_data.npy", kDir / "ntu3d_expected_test.npy");
  REQUIRE(npy::load<std::int64_t>(d / "ntu/train_label.npy") == std::vector<std::int64_t>{0, 2});
}

TEST_CASE("pyskl 2D COCO pickles (protocols 4 and 5, float16) import bit-exact: top persons, score channel, PreNormalize2D",
          "[unit][pyskl]") {
  test::TempDir d("pyskl");
  for (const char* f : {"coco2d_p4.pkl", "coco2d_p5.pkl"}) {
    const stdfs::path out = d / f;
    imp::import_pyskl(pyskl_options(f, out, {"train", "val"}));
    data::Dataset ds(out);
    REQUIRE(ds.meta().layout.name == "coco17");
    REQUIRE(ds.meta().channels == 3);  // x, y, keypoint_score
    REQUIRE(ds.meta().units == "image-normalised");
    REQUIRE(ds.meta().coords == 2);  // the rotation augmentation leaves the score channel
    require_same(out / "train_data.npy", kDir / "coco2d_expected_train.npy");
    require_same(out / "test_data.npy", kDir / "coco2d_expected_test.npy");
  }
  // without the score channel: two channels, the coordinates unchanged
  auto o = pyskl_options("coco2d_p4.pkl", d / "noscore", {"train", "val"});
  o.score = false;
  imp::import_pyskl(o);
  std::vector<std::int64_t> s;
  const auto x = npy::load<float>(d / "noscore/train_data.npy", &s);
  REQUIRE(s == std::vector<std::int64_t>{2, 2, 6, 17, 2});
  const auto full = npy::load<float>(kDir / "coco2d_expected_train.npy");
  const std::size_t per_c = 6 * 17 * 2;
  REQUIRE(std::equal(x.begin(), x.begin() + 2 * per_c, full.begin()));
}

TEST_CASE("pyskl hostile files name the file and the sample", "[unit][pyskl]") {
  test::TempDir d("pyskl");
  const std::vector<std::string> splits = {"train", "val"};
  auto e = error_of(pyskl_options("truncated.pkl", d / "a", splits));
  CHECK(e.find("truncated.pkl: truncated pickle") != std::string::npos);
  e = error_of(pyskl_options("short_array.pkl", d / "b", splits));
  CHECK(e.find("short_array.pkl: sample 'clip1': 'keypoint': the array declares shape (1, 4, 17, 2)") !=
        std::string::npos);
  CHECK(e.find("holds 16 bytes") != std::string::npos);
  e = error_of(pyskl_options("joint_count.pkl", d / "c", splits));
  CHECK(e.find("sample 'clip2' has 16 joints") != std::string::npos);
  auto o = pyskl_options("label_range.pkl", d / "d", splits);
  o.classes = kDir / "classes2.txt";
  e = error_of(o);
  CHECK(e.find("label_range.pkl: sample 'clip2': label 5 is outside the class list (0..1)") != std::string::npos);
  e = error_of(pyskl_options("coco2d_p4.pkl", d / "e", {"train", "xsub_val"}));
  CHECK(e.find("no split 'xsub_val' (the file has: train, val)") != std::string::npos);
  for (const char* out : {"a", "b", "c", "d", "e"}) REQUIRE_FALSE(stdfs::exists(d / out));  // nothing half-written
}

TEST_CASE("pyskl --skip-bad leaves the bad sample out and lists it", "[unit][pyskl]") {
  test::TempDir d("pyskl");
  auto o = pyskl_options("short_array.pkl", d / "ok", {"train", "val"});
  o.skip_bad = true;
  auto rep = imp::import_pyskl(o);
  REQUIRE(rep.skipped.size() == 1);
  CHECK(rep.skipped[0].find("sample 'clip1'") != std::string::npos);
  REQUIRE(rep.datasets[0].splits == std::vector<std::pair<std::string, std::int64_t>>{{"train", 2}, {"test", 0}});
}

TEST_CASE("prepare pyskl on the command line", "[smoke][pyskl]") {
  test::TempDir d("pyskl");
  auto r = test::run_cli("prepare pyskl --ann " + (kDir / "coco2d_p5.pkl").string() + " --out " + (d / "x").string() +
                         " --split train,val --persons 1");
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE(r.output.find("train 2 test 1") != std::string::npos);
  data::Dataset ds(d / "x");
  REQUIRE(ds.meta().persons == 1);
  r = test::run_cli("prepare pyskl --ann " + (kDir / "missing.pkl").string() + " --out " + (d / "y").string());
  REQUIRE(r.code == 1);
  REQUIRE(r.output.find("missing.pkl: cannot open") != std::string::npos);
}

TEST_CASE("a 2D pyskl dataset (COCO-17, x, y, score) runs through the whole pipeline", "[e2e][pyskl]") {
  // tools/make_pyskl_fixtures.py's synthetic2d.pkl: 4 classes told apart by body position and a
  // wrist rhythm, float16 keypoints + scores at protocol 4 (as pyskl's HRNet files)
  test::TempDir d("pyskl-run");
  auto r = test::run_cli("prepare pyskl --ann " + (kDir / "synthetic2d.pkl").string() + " --out " +
                         (d / "ds").string() + " --split train,val --persons 1");
  INFO(r.output);
  REQUIRE(r.code == 0);
  data::Dataset ds(d / "ds");
  REQUIRE(ds.meta().layout.name == "coco17");
  REQUIRE(ds.meta().channels == 3);
  {
    std::ofstream f(d / "tiny2d.json");
    f << R"({"name": "tiny2d", "dataset": ")" << (d / "ds").string() << R"(",
      "noise": {"type": "symmetric", "ratio": 0.2, "seed": 3},
      "train": {"epochs": 12, "batch_size": 8, "model": {"base_channels": 8}, "threads": 1,
                "data": {"window": 16, "min_crop": 16, "random_rot": false},
                "schedule": {"kind": "step", "warmup_epochs": 1, "steps": [10]}},
      "coteach": {"method": {"num_gradual": 3}},
      "moe": {"train": {"epochs": 3, "batch_size": 8}, "cache_experts": true, "gate_base_channels": 8}})";
  }
  r = test::run_cli("run --config " + (d / "tiny2d.json").string() + " --out " + (d / "runs").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto s = json::read_file(d / "runs/tiny2d/summary.json");
  std::map<std::string, double> last;
  for (const auto& row : s["rows"])
    if (row.value("selection", "") == "last" || !last.count(row["method"].get<std::string>()))
      last[row["method"].get<std::string>()] = row["top1"].get<double>();
  REQUIRE(last.count("noiseerasar") == 1);
  CHECK(last.at("ce") >= 0.6);  // the 2-D data is learned (chance: 0.25; 0.875 when written)
  // the CM-MoE gate weighed the three experts of the 3-channel data per sample (weights sum to 1)
  double gate = 0;
  for (const auto& [k, w] : s["gate_weights_test"].items()) gate += w.get<double>();
  CHECK(gate == Approx(1.0).margin(1e-4));
  std::vector<std::int64_t> shape;
  npy::load<float>(d / "runs/tiny2d/moe/test_scores.npy", &shape);
  CHECK(shape == std::vector<std::int64_t>{16, 4});
}
