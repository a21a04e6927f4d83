// prepare subset: a seeded per-class draw or a listed subset of a dataset's training split.
#include <catch2/catch.hpp>

#include <fstream>
#include <map>

#include "common/error.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/subset.h"
#include "test_util.h"

using namespace ne;
namespace sfs = std::filesystem;

namespace {

// A 3-class dataset of one-frame, one-channel samples (20 joints) whose value is its row (train: 5 + 4 + 3 rows
// of classes 0, 1, 2 interleaved; test: 3 rows), every sample named.
sfs::path tiny_dataset(const sfs::path& dir) {
  data::DatasetMeta m;
  m.name = "tiny";
  m.num_classes = 3;
  m.class_names = {"a", "b", "c"};
  m.channels = 1;
  m.max_frames = 1;
  m.persons = 1;
  m.layout = ucla20_layout();
  data::DatasetWriter w(dir, m);
  const std::vector<std::int64_t> train = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 0};
  w.begin_split("train");
  for (std::size_t i = 0; i < train.size(); ++i) {
    const std::vector<float> v(20, 1.0f + i);
    w.add(v.data(), train[i], "tr" + std::to_string(i));
  }
  w.end_split();
  w.begin_split("test");
  for (int i = 0; i < 3; ++i) {
    const std::vector<float> v(20, 100.0f + i);
    w.add(v.data(), i, "te" + std::to_string(i));
  }
  w.end_split();
  w.finish();
  return dir;
}


}  // namespace

TEST_CASE("draw_per_class keeps N of every class, in split order, the same for a seed", "[unit]") {
  const std::vector<std::int64_t> labels = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 0};
  const auto a = data::import::draw_per_class(labels, 3, 2, 7);
  REQUIRE(a.size() == 6);
  CHECK(std::is_sorted(a.begin(), a.end()));
  std::map<std::int64_t, int> per;
  for (auto r : a) ++per[labels[r]];
  CHECK(per == std::map<std::int64_t, int>{{0, 2}, {1, 2}, {2, 2}});
  CHECK(data::import::draw_per_class(labels, 3, 2, 7) == a);
  // another seed draws another subset (with 5 x 4 x 3 choose-2 combinations, seeds 1..20 cannot all agree)
  bool differs = false;
  for (std::uint64_t s = 1; s <= 20 && !differs; ++s) differs = data::import::draw_per_class(labels, 3, 2, s) != a;
  CHECK(differs);
  // all of the smallest class
  CHECK(data::import::draw_per_class(labels, 3, 3, 1).size() == 9);
  CHECK_THROWS_WITH(data::import::draw_per_class(labels, 3, 4, 1, {"a", "b", "c"}),
                    Catch::Contains("class 2 (c) has 3 samples, fewer than --per-class 4"));
  CHECK_THROWS_AS(data::import::draw_per_class(labels, 3, 0, 1), ConfigError);
}

TEST_CASE("rows_from_names_file reads names in split order and names the bad line", "[unit]") {
  test::TempDir d("ne-subset-names");
  const std::vector<std::string> names = {"x", "y", "z", "w"};
  test::write_file(d / "ok.txt", "# picked\nw\n\n  y\r\n");
  CHECK(data::import::rows_from_names_file(d / "ok.txt", names) == std::vector<std::int64_t>{1, 3});
  test::write_file(d / "unknown.txt", "x\nq\n");
  CHECK_THROWS_WITH(data::import::rows_from_names_file(d / "unknown.txt", names),
                    Catch::Contains("unknown.txt:2: sample 'q' is not in the split"));
  test::write_file(d / "twice.txt", "x\ny\nx\n");
  CHECK_THROWS_WITH(data::import::rows_from_names_file(d / "twice.txt", names),
                    Catch::Contains("twice.txt:3: sample 'x' listed twice (first on line 1)"));
  test::write_file(d / "empty.txt", "# nothing\n");
  CHECK_THROWS_WITH(data::import::rows_from_names_file(d / "empty.txt", names), Catch::Contains("lists no sample names"));
  CHECK_THROWS_WITH(data::import::rows_from_names_file(d / "missing.txt", names), Catch::Contains("missing.txt"));
}

TEST_CASE("make_subset writes the drawn training rows bit-exact, the test split whole, and --names reproduces it",
          "[unit]") {
  test::TempDir d("ne-subset");
  const auto parent = tiny_dataset(d / "parent");
  data::import::SubsetOptions o;
  o.from = parent;
  o.out = d / "sub";
  o.per_class = 2;
  o.seed = 3;
  data::import::make_subset(o);
  const data::Dataset sub(o.out), par(parent);
  const auto& tr = sub.split("train");
  REQUIRE(tr.size() == 6);
  const auto rows = data::import::draw_per_class(par.split("train").labels(), 3, 2, 3);
  for (std::int64_t i = 0; i < tr.size(); ++i) {
    CHECK(tr.sample(i)[0] == 1.0f + rows[i]);  // the row's value: the parent's sample itself
    CHECK(tr.labels()[i] == par.split("train").labels()[rows[i]]);
    CHECK(tr.names()[i] == "tr" + std::to_string(rows[i]));
  }
  REQUIRE(sub.split("test").size() == 3);
  for (int i = 0; i < 3; ++i) CHECK(sub.split("test").sample(i)[0] == 100.0f + i);
  CHECK(sub.meta().provenance.at("per_class") == 2);
  CHECK(sub.meta().class_names == par.meta().class_names);
  // the written names reproduce the subset
  data::import::SubsetOptions n;
  n.from = parent;
  n.out = d / "again";
  n.names = o.out / "train_names.txt";
  data::import::make_subset(n);
  const data::Dataset again(n.out);
  CHECK(again.split("train").labels() == tr.labels());
  CHECK(again.split("train").names() == tr.names());
  // both or neither of --per-class / --names, and the parent as its own output, are refused
  n.per_class = 2;
  CHECK_THROWS_AS(data::import::make_subset(n), ConfigError);
  o.out = parent;
  CHECK_THROWS_WITH(data::import::make_subset(o), Catch::Contains("is the parent dataset itself"));
  // a failed draw leaves no output folder
  o.out = d / "too-many";
  o.per_class = 9;
  CHECK_THROWS_AS(data::import::make_subset(o), DataError);
  CHECK_FALSE(sfs::exists(o.out));
}
