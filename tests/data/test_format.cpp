#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <fstream>

#include "common/error.h"
#include "common/json_util.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "data/meta.h"
#include "data/synth.h"
#include "test_util.h"

using namespace ne;
using namespace ne::data;

namespace {
long rss_kb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

DatasetMeta small_meta() {
  DatasetMeta m;
  m.name = "t";
  m.num_classes = 3;
  m.max_frames = 8;
  m.persons = 1;
  m.layout = ntu25_layout();
  m.splits = {{"train", 2}};
  return m;
}
}  // namespace

TEST_CASE("meta.json round trip and validation errors name the problem", "[unit][meta]") {
  auto m = small_meta();
  auto j = m.to_json();
  auto back = DatasetMeta::from_json(j, "meta.json");
  REQUIRE(back.num_classes == 3);
  REQUIRE(back.layout.inward == m.layout.inward);
  REQUIRE(back.layout.bone_pairs == m.layout.bone_pairs);
  REQUIRE(j["graph"]["index_base"] == 0);
  auto bad = j;
  bad["num_classes"] = 1;
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("num_classes"));
  bad = j;
  bad["joints"] = 24;
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("joints = 24"));
  bad = j;
  bad["graph"]["inward_edges"][0] = {0, 99};
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("out of range"));
  bad = j;
  bad["graph"]["bone_pairs"].erase(3);
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("24 bone pairs for 25 joints"));
  bad = j;
  bad["graph"]["bone_pairs"][3] = bad["graph"]["bone_pairs"][4];
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("joint 4 has two bone pairs"));
  bad = j;
  bad["graph"].erase("index_base");
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("index_base missing"));
  bad = j;
  bad["format_version"] = 7;
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("format_version 7"));
  bad = j;
  bad.erase("max_frames");
  REQUIRE_THROWS_WITH(DatasetMeta::from_json(bad, "m.json"), Catch::Contains("max_frames"));
  // 1-based graphs are accepted and converted
  auto one = j;
  one["graph"]["index_base"] = 1;
  one["graph"]["center"] = 21;
  for (auto& e : one["graph"]["inward_edges"]) e = {e[0].get<int>() + 1, e[1].get<int>() + 1};
  for (auto& e : one["graph"]["bone_pairs"]) e = {e[0].get<int>() + 1, e[1].get<int>() + 1};
  REQUIRE(DatasetMeta::from_json(one, "m.json").layout.inward == m.layout.inward);
}

TEST_CASE("synthetic dataset is deterministic for a seed, differs across seeds, splits by subject/view",
          "[unit][synth]") {
  SynthOptions o;
  o.classes = 3;
  o.subjects = 4;
  o.views = 2;
  o.reps = 1;
  o.max_frames = 50;
  o.min_length = 20;
  o.max_length = 50;
  auto a = synth_sequence(o, 1, 2, 1, 0), b = synth_sequence(o, 1, 2, 1, 0);
  REQUIRE(a == b);
  o.seed = 2;
  REQUIRE(synth_sequence(o, 1, 2, 1, 0) != a);
  // centred: joint 2 of person 1 at the origin in the first frame; person 2 absent for class 1
  const int T = 50, V = 25, M = 2;
  for (int c = 0; c < 3; ++c) {
    REQUIRE(std::abs(a[((c * T + 0) * V + 1) * M + 0]) < 0.1f);  // up to sensor jitter
    for (int t = 0; t < T; ++t) REQUIRE(a[((c * T + t) * V + 5) * M + 1] == 0.f);
  }
  // two-person class has a second person
  REQUIRE(synth_class_two_person(10));
  auto two = synth_sequence(o, 10, 0, 0, 0);
  float s = 0;
  for (int t = 0; t < 10; ++t) s += std::abs(two[((0 * T + t) * V + 5) * M + 1]);
  REQUIRE(s > 0.f);
  test::TempDir d;
  o.seed = 1;
  auto [ntr, nte] = write_synth_dataset(o, d / "xsub");
  REQUIRE(ntr == 2 * 2 * 3);  // subjects 1 and 3 (odd ids) x 2 views x 3 classes
  REQUIRE(nte == 2 * 2 * 3);
  Dataset ds(d / "xsub");
  for (auto& n : ds.split("train").names()) REQUIRE((n.substr(0, 4) == "S001" || n.substr(0, 4) == "S003"));
  o.benchmark = "xview";
  write_synth_dataset(o, d / "xview");
  Dataset dv(d / "xview");
  for (auto& n : dv.split("test").names()) REQUIRE(n.substr(4, 4) == "C001");
  REQUIRE(dv.meta().benchmark == "xview");
  o.classes = 40;
  REQUIRE_THROWS_AS(o.validate(), ConfigError);
}

TEST_CASE("loading memory-maps: opening and iterating a 180 MB split keeps the resident set small", "[unit][mmap]") {
  test::TempDir d;
  DatasetMeta m = small_meta();
  m.max_frames = 300;
  m.persons = 2;
  m.num_classes = 4;
  const std::int64_t N = 1000;  // 1000 x 3 x 300 x 25 x 2 floats = 180 MB
  {
    DatasetWriter w(d / "big", m);
    w.begin_split("train", N);
    std::vector<float> s(3 * 300 * 25 * 2);
    for (std::int64_t i = 0; i < N; ++i) {
      for (std::size_t k = 0; k < s.size(); ++k) s[k] = static_cast<float>((i + k) % 97) * 0.01f + 0.01f;
      w.add(s.data(), i % 4);
    }
    w.end_split();
    w.finish();
  }
  // measured before the dataset is opened: an eager read of the split in Dataset or Loader would show
  const long before = rss_kb();
  Dataset ds(d / "big");
  const auto& sp = ds.split("train");
  REQUIRE(sp.size() == N);
  LoaderOptions o;
  o.batch_size = 16;
  o.window = 64;
  Loader l(sp, m.layout, o);
  l.start_epoch(0);
  double checksum = 0;
  std::int64_t seen = 0;
  long peak = before;
  while (auto b = l.next()) {
    checksum += b->x[0].sum().item<double>();
    seen += b->index.size(0);
    peak = std::max(peak, rss_kb());
  }
  REQUIRE(seen == (N / 16) * 16);
  REQUIRE(checksum != 0.0);
  // the split is 180 MB; batches in flight are ~3 x 16 x 0.18 MB plus tensors: stay well under 60 MB
  INFO("RSS before " << before << " kB, peak " << peak << " kB");
  REQUIRE(peak - before < 60 * 1024);
}
