// prepare openpose: OpenPose --write_json folders written by a small generator of the documented
// layout (<sample>/<name>_<12-digit frame>_keypoints.json), BODY_25 and COCO-18, gaps, the
// --image-size normalisation, the labels CSV, and every hostile input a DataError naming the file
// and sample.
#include <catch2/catch.hpp>


#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "data/dataset.h"
#include "data/importers/openpose.h"
#include "import/pose_test_util.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;
namespace sfs = std::filesystem;
using Json = nlohmann::json;

namespace {

using test::data_error;
using test::write_text;

// One person of V joints: x = x0 + 10 j, y = y0 + 5 j (pixels), confidence c, joint 2 missing (0, 0, 0).
Json person(int V, double x0, double y0, double c) {
  Json k = Json::array();
  for (int j = 0; j < V; ++j) {
    k.push_back(j == 2 ? 0.0 : x0 + 10 * j);
    k.push_back(j == 2 ? 0.0 : y0 + 5 * j);
    k.push_back(j == 2 ? 0.0 : c);
  }
  return {{"person_id", {-1}}, {"pose_keypoints_2d", k}, {"face_keypoints_2d", Json::array()}};
}

std::string frame_text(const std::vector<Json>& people) { return Json{{"version", 1.3}, {"people", people}}.dump(); }

sfs::path frame_path(const sfs::path& root, const std::string& sample, int n) {
  return root / sample / fmt::format("{}_{:012d}_keypoints.json", sample, n);
}

void write_frame(const sfs::path& root, const std::string& sample, int n, const std::vector<Json>& people) {
  write_text(frame_path(root, sample, n), frame_text(people));
}

float at(const float* s, int T, int V, int M, int c, int t, int v, int m) { return s[((c * T + t) * V + v) * M + m]; }

imp::OpenposeOptions openpose_options(const test::TempDir& d) {
  imp::OpenposeOptions o;
  o.root = d / "root";
  o.labels = d / "labels.csv";
  o.out = d / "out";
  o.max_frames = 8;
  return o;
}

}  // namespace

TEST_CASE("openpose BODY_25: frame numbers with gaps, --image-size normalisation, stable top-2 per frame", "[unit][openpose]") {
  test::TempDir d("op");
  // s1: frames 10, 11, 13 (12 missing: a zero frame); frame 10: three people, the 2nd and 3rd tie
  write_frame(d / "root", "s1", 10, {person(25, 100, 200, 0.3), person(25, 300, 100, 0.6), person(25, 500, 50, 0.6)});
  write_frame(d / "root", "s1", 11, {});
  write_frame(d / "root", "s1", 13, {person(25, 40, 60, 0.5)});
  write_text(d / "root/s1/notes.txt", "other files are ignored");
  write_frame(d / "root", "s2", 0, {person(25, 10, 10, 0.9)});
  sfs::create_directories(d / "root/unlisted");
  write_text(d / "labels.csv", "sample,label,split\ns1,jump,train\ns2,sit,test\n");
  auto o = openpose_options(d);
  o.image_w = 640, o.image_h = 480;
  const auto rep = imp::import_openpose(o);
  data::Dataset ds(o.out);
  const auto& m = ds.meta();
  REQUIRE(m.layout.name == "body25");
  REQUIRE((m.joints() == 25 && m.persons == 2 && m.max_frames == 8 && m.channels == 3));
  REQUIRE(m.class_names == std::vector<std::string>{"jump", "sit"});
  const float* s = ds.split("train").sample(0);
  REQUIRE(ds.split("train").labels()[0] == 0);
  REQUIRE(ds.split("test").labels()[0] == 1);
  auto X = [](double x0, int j) { return j == 2 ? 0.f : static_cast<float>((x0 + 10 * j) / 640.0 - 0.5); };
  auto Y = [](double y0, int j) { return j == 2 ? 0.f : static_cast<float>((y0 + 5 * j) / 480.0 - 0.5); };
  for (int j = 0; j < 25; ++j) {
    CHECK(at(s, 8, 25, 2, 0, 0, j, 0) == X(300, j));  // the tie: the earlier person first
    CHECK(at(s, 8, 25, 2, 1, 0, j, 0) == Y(100, j));
    CHECK(at(s, 8, 25, 2, 0, 0, j, 1) == X(500, j));
    CHECK(at(s, 8, 25, 2, 2, 0, j, 1) == (j == 2 ? 0.f : 0.6f));
    CHECK(at(s, 8, 25, 2, 0, 3, j, 0) == X(40, j));  // frame 13 -> t 3
    for (int c = 0; c < 3; ++c) CHECK(at(s, 8, 25, 2, c, 2, j, 0) == 0.f);  // the gap
  }
  REQUIRE(ds.split("train").frames()[0] == 2);
  REQUIRE_THAT(rep.summary(), Catch::Contains("train 1 test 1") &&
                                  Catch::Contains("1 folders under --root are in no row of") && Catch::Contains("unlisted"));
}

TEST_CASE("openpose COCO-18: raw pixels with a warning, --classes and index labels, default split train", "[unit][openpose]") {
  test::TempDir d("op");
  write_frame(d / "root", "a", 0, {person(18, 100, 200, 0.5)});
  write_frame(d / "root", "b", 0, {person(18, 1, 2, 0.5), person(18, 3, 4, 0.7)});
  write_text(d / "labels.csv", "sample,label\r\na,2\r\nb,walk\r\n");
  write_text(d / "classes.txt", "sit\nstand\nrun\nwalk\n");
  auto o = openpose_options(d);
  o.classes = d / "classes.txt";
  o.persons = 1;
  const auto rep = imp::import_openpose(o);
  data::Dataset ds(o.out);
  REQUIRE(ds.meta().layout.name == "openpose18");
  REQUIRE(ds.meta().class_names.size() == 4);
  const auto& tr = ds.split("train");
  REQUIRE(tr.names() == std::vector<std::string>{"a", "b"});
  REQUIRE(tr.labels()[0] == 2);
  REQUIRE(tr.labels()[1] == 3);
  CHECK(at(tr.sample(0), 8, 18, 1, 0, 0, 1, 0) == 110.f);  // raw pixels
  CHECK(at(tr.sample(1), 8, 18, 1, 1, 0, 1, 0) == 9.f);    // the better person (0.7)
  CHECK(at(tr.sample(1), 8, 18, 1, 0, 0, 2, 0) == 0.f);
  REQUIRE(ds.split("test").size() == 0);
  REQUIRE_THAT(rep.summary(), Catch::Contains("no --image-size: x, y are raw pixels"));
  // every label an index and no --classes: class_0..class_<max>
  write_text(d / "labels.csv", "sample,label\na,2\nb,0\n");
  o.classes.clear();
  imp::import_openpose(o);
  REQUIRE(data::Dataset(o.out).meta().class_names == std::vector<std::string>{"class_0", "class_1", "class_2"});
}

TEST_CASE("openpose labels CSV: bad headers, fields, splits and labels outside the class list are named", "[unit][openpose]") {
  test::TempDir d("op");
  write_text(d / "classes.txt", "sit\nstand\n");
  struct Bad {
    std::string csv, message;
    bool classes;
  };
  const std::vector<Bad> bad = {
      {"name,label\na,sit\n", "labels.csv:1: header must be", true},
      {"sample,label\na,sit,train\n", "labels.csv:2: 3 fields, expected 2", true},
      {"sample,label,split\na,sit,val\n", "labels.csv:2: sample a: split 'val' is not train or test", true},
      {"sample,label\na,sit\na,stand\n", "labels.csv:3: sample 'a' listed twice", true},
      {"sample,label\na,dance\n", "labels.csv:2: sample a: label 'dance' is not in the class list (--classes", true},
      {"sample,label\na,0\nb,2\n", "labels.csv:3: sample b: label 2 outside the class list (0..1", true},
      {"sample,label\na,-1\n", "labels.csv:2: sample a: label -1 outside the class list", true},
      {"sample,label\na,sit\nb,1\n", "labels.csv:3: sample b: label 1 is an index but other labels are names", false},
      {"sample,label\n../x,sit\n", "is not a folder name", true},
      {"sample,label\na,sit\nb,sit\n", "labels.csv: 1 class(es): a dataset needs at least 2 (give --classes)", false},
  };
  for (const auto& b : bad) {
    write_text(d / "labels.csv", b.csv);
    INFO(b.csv);
    CHECK_THAT(data_error([&] { imp::read_openpose_labels(d / "labels.csv", b.classes ? d / "classes.txt" : sfs::path()); }),
               Catch::Contains(b.message));
  }
  write_text(d / "dup.txt", "sit\nsit\n");
  write_text(d / "labels.csv", "sample,label\na,sit\n");
  CHECK_THAT(data_error([&] { imp::read_openpose_labels(d / "labels.csv", d / "dup.txt"); }),
             Catch::Contains("dup.txt:2: class 'sit' listed twice"));
}

TEST_CASE("openpose: every hostile frame or folder is a DataError naming the file and sample, --skip-bad lists them", "[unit][openpose]") {
  test::TempDir d("op");
  const std::string good = frame_text({person(25, 10, 10, 0.5)});
  struct Bad {
    std::string sample, text, message;  // text empty: a folder without frames
  };
  Json short_person = person(25, 1, 1, 0.5);
  short_person["pose_keypoints_2d"].erase(short_person["pose_keypoints_2d"].begin());
  const std::vector<Bad> bad = {
      {"notjson", "people: none", "notjson_000000000001_keypoints.json: invalid JSON"},
      {"truncated", good.substr(0, good.size() - 7), "truncated_000000000001_keypoints.json: invalid JSON"},
      {"nan", "{\"people\": [{\"pose_keypoints_2d\": [NaN]}]}", "nan_000000000001_keypoints.json: invalid JSON"},
      {"inf", "{\"people\": [{\"pose_keypoints_2d\": [1e999]}]}", "inf_000000000001_keypoints.json: invalid JSON"},
      {"count", frame_text({short_person}), "count_000000000001_keypoints.json: person 0: pose_keypoints_2d has 74 numbers, expected 75 (BODY_25) or 54 (COCO-18)"},
      {"coco", frame_text({person(18, 1, 1, 0.5)}), "coco_000000000001_keypoints.json: sample coco: 54 numbers per person (COCO-18), but"},
      {"mixed", frame_text({person(25, 1, 1, 0.5), person(18, 1, 1, 0.5)}), "mixed_000000000001_keypoints.json: person 1: 54 numbers but person 0 has 75"},
      {"nopeople", "{\"version\": 1.3}", "nopeople_000000000001_keypoints.json: 'people' missing"},
      {"string", Json{{"people", {Json{{"pose_keypoints_2d", std::vector<std::string>(75, "a")}}}}}.dump(),
       "string_000000000001_keypoints.json: person 0 number 0: not a number (string)"},
      {"empty", "", "empty: sample folder with no *_keypoints.json frames"},
      {"late", "late", "late_000000000009_keypoints.json: sample late: frame 8 (number 9) beyond --max-frames 8"},
      {"missing", "missing", "missing: sample folder missing"},
  };
  std::string csv = "sample,label\ngood,b\n";
  for (const auto& b : bad) csv += b.sample + ",a\n";
  for (const auto& b : bad) {
    test::TempDir one("op1");
    write_frame(one / "root", "good", 0, {person(25, 10, 10, 0.5)});
    write_text(one / "labels.csv", "sample,label\ngood,b\n" + b.sample + ",a\n");
    auto put = [&](const sfs::path& root) {
      if (b.sample == "empty") {
        write_text(root / "empty/readme.txt", "no frames");
      } else if (b.sample == "late") {
        write_text(frame_path(root, "late", 1), good);
        write_text(frame_path(root, "late", 9), good);
      } else if (b.sample != "missing") {
        write_text(frame_path(root, b.sample, 1), b.text);
      }
    };
    put(one / "root");
    put(d / "root");
    auto o = openpose_options(one);
    const std::string msg = data_error([&] { imp::import_openpose(o); });
    INFO(b.sample << ": " << msg);
    CHECK_THAT(msg, Catch::Contains(b.message));
    CHECK_FALSE(sfs::exists(o.out));
  }
  write_frame(d / "root", "good", 0, {person(25, 10, 10, 0.5)});
  write_text(d / "labels.csv", csv);
  auto o = openpose_options(d);
  o.skip_bad = true;
  const auto rep = imp::import_openpose(o);
  REQUIRE(rep.skipped.size() == bad.size());
  REQUIRE(data::Dataset(o.out).split("train").names() == std::vector<std::string>{"good"});
  // a name without the 12-digit number; no frame with a person anywhere
  test::TempDir e("op2");
  write_text(e / "root/x/x_12_keypoints.json", good);
  write_text(e / "labels.csv", "sample,label\nx,a\ny,b\n");
  write_frame(e / "root", "y", 0, {person(25, 1, 1, 0.5)});
  CHECK_THAT(data_error([&] { imp::import_openpose(openpose_options(e)); }),
             Catch::Contains("x_12_keypoints.json: no 12-digit frame number"));
  sfs::remove(e / "root/x/x_12_keypoints.json");
  write_frame(e / "root", "x", 0, {});
  write_frame(e / "root", "y", 0, {});
  CHECK_THAT(data_error([&] { imp::import_openpose(openpose_options(e)); }), Catch::Contains("cannot tell BODY_25 from COCO-18"));
}

TEST_CASE("prepare openpose through the binary: options checked, the summary", "[smoke][openpose]") {
  test::TempDir d("op-cli");
  write_frame(d / "root", "a", 0, {person(18, 100, 200, 0.5)});
  write_frame(d / "root", "b", 0, {person(18, 100, 200, 0.5)});
  write_text(d / "labels.csv", "sample,label\na,wave\nb,clap\n");
  const std::string base = "prepare openpose --root " + (d / "root").string() + " --labels " +
                           (d / "labels.csv").string() + " --out " + (d / "ds").string();
  auto r = test::run_cli(base + " --image-size 640,480 --persons 1");
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Catch::Contains("train 2 test 0"));
  auto bad = test::run_cli(base + " --image-size 640x480");
  REQUIRE(bad.code == 2);
  REQUIRE_THAT(bad.output, Catch::Contains("--image-size must be W,H"));
  auto many = test::run_cli(base + " --persons 6");
  REQUIRE(many.code == 2);
  REQUIRE_THAT(many.output, Catch::Contains("--persons must be in 1..5"));
}
