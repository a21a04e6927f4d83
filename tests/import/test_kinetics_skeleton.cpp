// prepare kinetics-skeleton: the feeder's rules on synthetic clips written by a small generator of
// the documented format, the real samples of ../shared/data bit for bit against
// tools/kinetics_reference.py's output (tests/import/data/kinetics/reference.npz), every hostile
// input a DataError naming the file, and the openpose18 / body25 layouts.
#include <catch2/catch.hpp>

#include <cstring>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/kinetics_skeleton.h"
#include "data/importers/npz_reader.h"
#include "import/pose_test_util.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;
namespace sfs = std::filesystem;
using Json = nlohmann::json;

namespace {

using test::data_error;
using test::write_text;

// One person of 18 joints: x = x0 + 0.01 j, y = y0 + 0.02 j, every score `s` but joint 3's (0:
// missing, so its x, y must come out 0).
Json person(double x0, double y0, double s) {
  Json pose = Json::array(), score = Json::array();
  for (int j = 0; j < 18; ++j) {
    pose.push_back(x0 + 0.01 * j);
    pose.push_back(y0 + 0.02 * j);
    score.push_back(j == 3 ? 0.0 : s);
  }
  return {{"pose", pose}, {"score", score}};
}

Json frame(int index, std::vector<Json> people) { return {{"frame_index", index}, {"skeleton", people}}; }

void write_clip(const sfs::path& p, int label_index, const std::string& label, const std::vector<Json>& frames) {
  write_text(p, Json{{"data", frames}, {"label", label}, {"label_index", label_index}}.dump());
}

Json entry(bool has, const std::string& label, int index) {
  return {{"has_skeleton", has}, {"label", label}, {"label_index", index}};
}

// sample value (C, T, V, M)
float at(const float* s, int T, int M, int c, int t, int v, int m) { return s[((c * T + t) * 18 + v) * M + m]; }

// What the feeder stores for person(x0, y0, s) at joint v: float32 of the double arithmetic.
float px(double x0, int v) { return v == 3 ? 0.f : static_cast<float>(x0 + 0.01 * v - 0.5); }
float py(double y0, int v) { return v == 3 ? 0.f : static_cast<float>(y0 + 0.02 * v - 0.5); }

imp::KineticsOptions kinetics_options(const test::TempDir& d) {
  imp::KineticsOptions o;
  o.root = d / "root";
  o.labels = {d / "labels.json"};
  o.out = d / "out";
  o.num_classes = 4;
  o.max_frames = 6;
  return o;
}

}  // namespace

TEST_CASE("kinetics-skeleton: frame_index rows, the first 5 persons, centring, stable top-2 by summed score", "[unit][kinetics]") {
  test::TempDir d("kin");
  // frame 1: A (0.5) B (0.9) C (0.9): B and C tie, B (the earlier) first. frame 3: six persons,
  // the 6th the best but beyond the feeder's 5. frames 0, 2, 4, 5: none.
  write_clip(d / "root/train/clipA.json", 2, "wave",
             {frame(1, {person(0.1, 0.2, 0.5), person(0.3, 0.4, 0.9), person(0.6, 0.7, 0.9)}),
              frame(3, {person(0.1, 0.1, 0.2), person(0.2, 0.2, 0.1), person(0.3, 0.3, 0.4), person(0.4, 0.4, 0.3),
                        person(0.5, 0.5, 0.05), person(0.9, 0.9, 1.0)})});
  write_clip(d / "root/val/clipB.json", 1, "clap", {frame(0, {person(0.5, 0.5, 0.7)})});
  write_text(d / "labels.json", Json{{"clipB", entry(true, "clap", 1)}, {"gone", entry(false, "wave", 2)}}.dump());
  auto o = kinetics_options(d);
  const auto rep = imp::import_kinetics_skeleton(o);
  data::Dataset ds(o.out);
  const auto& m = ds.meta();
  REQUIRE(m.layout.name == "openpose18");
  REQUIRE((m.channels == 3 && m.max_frames == 6 && m.joints() == 18 && m.persons == 2 && m.num_classes == 4));
  REQUIRE(m.class_names == std::vector<std::string>{"class_0", "clap", "wave", "class_3"});
  const auto& tr = ds.split("train");
  REQUIRE(tr.size() == 1);
  REQUIRE(tr.names()[0] == "clipA");
  REQUIRE(tr.labels()[0] == 2);
  const float* s = tr.sample(0);
  for (int v = 0; v < 18; ++v) {
    CHECK(at(s, 6, 2, 0, 1, v, 0) == px(0.3, v));  // B
    CHECK(at(s, 6, 2, 1, 1, v, 0) == py(0.4, v));
    CHECK(at(s, 6, 2, 0, 1, v, 1) == px(0.6, v));  // C
    CHECK(at(s, 6, 2, 2, 1, v, 1) == (v == 3 ? 0.f : 0.9f));
    CHECK(at(s, 6, 2, 0, 3, v, 0) == px(0.3, v));  // 0.4: the 6th person (1.0) was dropped
    CHECK(at(s, 6, 2, 0, 3, v, 1) == px(0.4, v));  // 0.3
    for (int t : {0, 2, 4, 5})
      for (int c = 0; c < 3; ++c) CHECK(at(s, 6, 2, c, t, v, 0) == 0.f);  // empty rows: 0, not -0.5
  }
  const float* b = ds.split("test").sample(0);
  CHECK(at(b, 6, 2, 0, 0, 0, 0) == px(0.5, 0));
  CHECK(at(b, 6, 2, 0, 0, 0, 1) == 0.f);
  REQUIRE_THAT(rep.summary(), Catch::Contains("train 1 test 1") && Catch::Contains("1 clips in no label file") &&
                                  Catch::Contains("clipA"));
  CHECK(ds.meta().coords == 2);  // (x, y, score): the rotation augmentation turns x, y only
}

TEST_CASE("kinetics-skeleton: has_skeleton false is left out and counted, split folder names, a repeated frame_index overwrites", "[unit][kinetics]") {
  test::TempDir d("kin");
  write_clip(d / "root/kinetics_train/a.json", 0, "x", {frame(2, {person(0.1, 0.1, 0.5), person(0.2, 0.2, 0.6)}),
                                                         frame(2, {person(0.3, 0.3, 0.4)})});
  write_clip(d / "root/kinetics_train/empty.json", 0, "x", {});
  write_text(d / "root/kinetics_train/gone.json", "not even JSON");  // never read
  write_text(d / "labels.json", Json{{"a", entry(true, "x", 0)}, {"empty", entry(true, "x", 0)},
                                     {"gone", entry(false, "x", 0)}}.dump());
  auto o = kinetics_options(d);
  const auto rep = imp::import_kinetics_skeleton(o);
  REQUIRE_THAT(rep.summary(), Catch::Contains("train 2 test 0") &&
                                  Catch::Contains("1 clips left out: has_skeleton false in the label file (as the feeder): gone") &&
                                  Catch::Contains("no folder for split test"));
  data::Dataset ds(o.out);
  const float* s = ds.split("train").sample(0);
  // frame 2: slot 0 overwritten by the second entry (0.4), slot 1 kept from the first (0.6): 0.6 first
  CHECK(at(s, 6, 2, 2, 2, 0, 0) == 0.6f);
  CHECK(at(s, 6, 2, 2, 2, 0, 1) == 0.4f);
  CHECK(ds.split("train").frames()[1] == 0);  // a clip without frames is all zeros
  // both spellings of one split is an error
  sfs::create_directories(d / "root/train");
  REQUIRE_THROWS_WITH(imp::import_kinetics_skeleton(o), Catch::Contains("both train/ and kinetics_train/"));
}

TEST_CASE("kinetics-skeleton: every hostile clip is a DataError naming the file, --skip-bad lists them", "[unit][kinetics]") {
  test::TempDir d("kin");
  const Json ok = frame(1, {person(0.1, 0.1, 0.5)});
  Json short_pose = person(0.1, 0.1, 0.5);
  short_pose["pose"].erase(short_pose["pose"].begin());
  Json short_score = person(0.1, 0.1, 0.5);
  short_score["score"].push_back(0.5);
  const std::string good = Json{{"data", {ok}}, {"label", "x"}, {"label_index", 1}}.dump();
  struct Bad {
    std::string name, text, message;
  };
  const std::vector<Bad> bad = {
      {"notjson", "{\"data\": [}", "invalid JSON"},
      {"truncated", good.substr(0, good.size() / 2), "invalid JSON"},
      {"nan", "{\"data\": [{\"frame_index\": 1, \"skeleton\": [{\"pose\": [NaN], \"score\": []}]}], \"label_index\": 1}",
       "invalid JSON"},
      {"inf", "{\"data\": [{\"frame_index\": 1, \"skeleton\": [{\"pose\": [1e999], \"score\": []}]}], \"label_index\": 1}",
       "invalid JSON"},
      {"joints", Json{{"data", {frame(1, {short_pose})}}, {"label_index", 1}}.dump(), "data[0] (frame_index 1) person 0: 'pose' must hold 36 numbers"},
      {"scores", Json{{"data", {frame(1, {short_score})}}, {"label_index", 1}}.dump(), "'score' must hold 18 numbers, got 19"},
      {"string", Json{{"data", {frame(1, {Json{{"pose", std::vector<std::string>(36, "a")}, {"score", std::vector<double>(18, 1.0)}}})}}, {"label_index", 1}}.dump(),
       "person 0: pose x of joint 0: not a number (string)"},
      {"late", Json{{"data", {frame(6, {person(0.1, 0.1, 0.5)})}}, {"label_index", 1}}.dump(), "data[0] (frame_index 6): frame_index outside 0..5 (--max-frames 6)"},
      {"negative", Json{{"data", {frame(-1, {})}}, {"label_index", 1}}.dump(), "frame_index outside 0..5"},
      {"nolabel", Json{{"data", {ok}}}.dump(), "missing key 'label_index'"},
      {"range", Json{{"data", {ok}}, {"label_index", 4}}.dump(), "sample range: label 4 outside 0..3 (--num-classes 4)"},
      {"disagree", Json{{"data", {ok}}, {"label_index", 2}}.dump(), "label_index 2 but the label file gives 1 for 'disagree'"},
      {"conflict", Json{{"data", {ok}}, {"label", "other"}, {"label_index", 1}}.dump(), "class 1 is named 'other' but"},
  };
  Json labels = {{"disagree", entry(true, "x", 1)}};
  for (const auto& b : bad) {
    test::TempDir one("kin1");
    write_text(one / "root/val/good.json", good);
    write_text(one / "root/val" / (b.name + ".json"), b.text);
    write_text(one / "labels.json", labels.dump());
    auto o = kinetics_options(one);
    const std::string msg = data_error([&] { imp::import_kinetics_skeleton(o); });
    INFO(b.name << ": " << msg);
    CHECK_THAT(msg, Catch::Contains(b.name + ".json") && Catch::Contains(b.message));
    CHECK_FALSE(sfs::exists(o.out));
    write_text(d / "root/val" / (b.name + ".json"), b.text);
  }
  write_text(d / "root/val/good.json", good);
  write_text(d / "labels.json", labels.dump());
  auto o = kinetics_options(d);
  o.skip_bad = true;
  const auto rep = imp::import_kinetics_skeleton(o);
  REQUIRE(rep.skipped.size() == bad.size());
  REQUIRE_THAT(rep.summary(), Catch::Contains("train 0 test 1") && Catch::Contains("skipped files (13)") &&
                                  Catch::Contains("truncated.json: invalid JSON"));
  REQUIRE(data::Dataset(o.out).split("test").names() == std::vector<std::string>{"good"});
}

TEST_CASE("kinetics-skeleton: label files are checked, conflicting entries and class names named", "[unit][kinetics]") {
  test::TempDir d("kin");
  write_text(d / "a.json", Json{{"x", entry(true, "run", 1)}}.dump());
  write_text(d / "b.json", Json{{"x", entry(true, "run", 2)}}.dump());
  write_text(d / "c.json", Json{{"y", entry(true, "walk", 1)}}.dump());
  write_text(d / "d.json", Json{{"z", {{"has_skeleton", true}, {"label", "run"}}}}.dump());
  write_text(d / "e.json", "[1, 2]");
  CHECK_THAT(data_error([&] { imp::read_kinetics_labels({d / "a.json", d / "b.json"}); }),
             Catch::Contains("b.json: entry 'x': differs from its entry in") && Catch::Contains("a.json"));
  CHECK_THAT(data_error([&] { imp::read_kinetics_labels({d / "a.json", d / "c.json"}); }),
             Catch::Contains("c.json: entry 'y': class 1 is named 'walk' but") && Catch::Contains("names it 'run'"));
  CHECK_THAT(data_error([&] { imp::read_kinetics_labels({d / "d.json"}); }),
             Catch::Contains("d.json: entry 'z': missing key 'label_index'"));
  CHECK_THAT(data_error([&] { imp::read_kinetics_labels({d / "e.json"}); }), Catch::Contains("e.json: expected an object"));
  const auto l = imp::read_kinetics_labels({d / "a.json", d / "a.json"});  // the same entry twice is fine
  REQUIRE(l.by_id.at("x").label_index == 1);
  REQUIRE(l.names.names(3) == std::vector<std::string>{"class_0", "run", "class_2"});
}

TEST_CASE("kinetics-skeleton: the real samples equal tools/kinetics_reference.py bit for bit", "[unit][kinetics]") {
  const sfs::path S = sfs::path(NE_SHARED_DATA) / "kinetics-skeleton-samples";
  if (!sfs::exists(S / "train") || !sfs::exists(S / "val")) {
    WARN("skipped: " NE_SHARED_DATA "/kinetics-skeleton-samples is absent");
    return;
  }
  test::TempDir d("kin-real");
  imp::KineticsOptions o;
  o.root = S;
  o.labels = {S / "kinetics_val_label.json"};
  o.out = d / "out";
  const auto rep = imp::import_kinetics_skeleton(o);
  REQUIRE_THAT(rep.summary(), Catch::Contains("train 3 test 2") && Catch::Contains("3 clips in no label file"));
  data::Dataset ds(o.out);
  REQUIRE(ds.meta().class_names.size() == 400);
  CHECK(ds.meta().class_names[317] == "smoking hookah");
  CHECK(ds.meta().class_names[91] == "dining");  // from the clip itself (the train label file is absent)
  imp::NpzReader ref(sfs::path(__FILE__).parent_path() / "data/kinetics/reference.npz");
  auto data = ref.open("data");
  auto label = ref.open("label");
  REQUIRE(data->header().shape == std::vector<std::int64_t>{5, 3, 300, 18, 2});
  std::vector<float> want(data->row_bytes() / sizeof(float));
  std::int64_t lab = 0;
  std::int64_t row = 0;
  for (const char* split : {"train", "test"}) {
    const auto& sp = ds.split(split);
    for (std::int64_t i = 0; i < sp.size(); ++i, ++row) {
      data->read_rows(want.data(), 1);
      label->read_rows(&lab, 1);
      INFO(sp.names()[i]);
      CHECK(sp.labels()[i] == lab);
      CHECK(std::memcmp(sp.sample(i), want.data(), data->row_bytes()) == 0);
    }
  }
  REQUIRE(row == 5);
  CHECK(ds.split("train").names() == std::vector<std::string>{"cU1fyH2QssA", "kkwHdOvpCoc", "sAP-xS5P0Bw"});
}

TEST_CASE("openpose18 and body25 layouts: named, valid trees towards the neck", "[unit][kinetics]") {
  for (const char* name : {"openpose18", "body25"}) {
    const auto l = layout_by_name(name);
    INFO(name);
    REQUIRE(l.name == name);
    REQUIRE(l.center == 1);
    l.validate(name);
    REQUIRE(static_cast<int>(l.inward.size()) == l.num_joints - 1);
    // every joint reaches the centre by its parents
    std::vector<int> parent(l.num_joints, -1);
    for (auto [c, p] : l.inward) {
      REQUIRE(parent[c] < 0);
      parent[c] = p;
    }
    for (int v = 0; v < l.num_joints; ++v) {
      int u = v, steps = 0;
      while (u != l.center && steps++ < l.num_joints) u = parent[u];
      CHECK(u == l.center);
    }
  }
  REQUIRE(layout_by_name("openpose18").num_joints == 18);
  REQUIRE(layout_by_name("body25").num_joints == 25);
  REQUIRE_THROWS_WITH(layout_by_name("nonesuch"), Catch::Contains("openpose18") && Catch::Contains("body25"));
}

TEST_CASE("prepare kinetics-skeleton through the binary, then train 1 epoch on the 2-D dataset", "[smoke][kinetics]") {
  test::TempDir d("kin-cli");
  // 2 classes x (4 train + 2 val) clips of 12 frames, one or two people; class 1 raises the arms
  for (int k = 0; k < 12; ++k) {
    const int label = k % 2;
    std::vector<Json> frames;
    for (int t = 1; t <= 12; ++t) {
      const double lift = label ? 0.02 * t : 0.0;
      std::vector<Json> people = {person(0.3 + 0.01 * k, 0.2 + lift, 0.8)};
      if (k % 3 == 0) people.push_back(person(0.6, 0.5, 0.3));
      frames.push_back(frame(t, people));
    }
    write_clip(d / "root" / (k < 8 ? "train" : "val") / ("c" + std::to_string(k) + ".json"), label,
               label ? "raise" : "stand", frames);
  }
  write_text(d / "labels.json", "{}");
  const std::string out = (d / "ds").string();
  auto r = test::run_cli("prepare kinetics-skeleton --root " + (d / "root").string() + " --labels " +
                         (d / "labels.json").string() + " --out " + out + " --num-classes 2 --max-frames 16");
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Catch::Contains("train 8 test 4"));
  auto bad = test::run_cli("prepare kinetics-skeleton --root " + (d / "root").string() + " --labels " +
                           (d / "labels.json").string() + " --out " + out + " --num-classes 2 --max-frames 8");
  REQUIRE(bad.code == 1);
  REQUIRE_THAT(bad.output, Catch::Contains("c0.json: data[7] (frame_index 8): frame_index outside 0..7 (--max-frames 8)"));
  auto t = test::run_cli("train --dataset " + out + " --base-channels 8 --window 8 --batch-size 4 --epochs 1 " +
                         "--out " + (d / "runs").string() + " --name k");
  INFO(t.output);
  REQUIRE(t.code == 0);
  REQUIRE(sfs::exists(d / "runs/k/result.json"));
}
