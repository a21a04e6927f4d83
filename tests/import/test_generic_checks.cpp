// The generic importer must not silently mis-read a third-party dataset: edge directions, the true
// frame count of each sequence, samples in no split, output independent of the manifest order,
// 2-D skeletons, and `--dry-run`.
#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>

#include "common/error.h"
#include "data/dataset.h"
#include "data/importers/generic.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;
namespace sfs = std::filesystem;
using Catch::Contains;

namespace {
const sfs::path kGenericFixtures = sfs::path(__FILE__).parent_path() / "data" / "generic";

// Every file under d (relative path -> contents).
std::vector<std::pair<std::string, std::string>> tree(const sfs::path& d) {
  std::vector<std::pair<std::string, std::string>> v;
  if (sfs::exists(d))
    for (const auto& e : sfs::recursive_directory_iterator(d))
      if (e.is_regular_file()) v.emplace_back(sfs::relative(e.path(), d).string(), test::read_file(e.path()));
  std::sort(v.begin(), v.end());
  return v;
}

// One frame of a 4-joint, 3-channel, 1-person skeleton: joint v at (v + off, 2 v, 1).
std::string frame4(float off) {
  std::string s;
  for (int v = 0; v < 4; ++v) s += fmt::format("{}{} {} 1", v ? " " : "", v + off, 2 * v);
  return s + "\n";
}

std::string manifest(const std::string& skeleton, const std::string& samples, const std::string& extra = "") {
  return R"({"name": "t", "num_classes": 2, "channels": 3, "persons": 1, )" + extra + R"("skeleton": )" + skeleton +
         R"(, "samples": [)" + samples + "]}";
}

imp::GenericOptions generic_options(const sfs::path& m, const sfs::path& out) {
  imp::GenericOptions o;
  o.manifest = m;
  o.out = out;
  return o;
}
}  // namespace

TEST_CASE("generic skeleton: undirected 'edges' are oriented breadth-first from the centre", "[smoke][generic]") {
  test::TempDir d("gen-undirected");
  test::write_file(d / "a.csv", frame4(0) + frame4(1));
  // the chain 1 - 2 - 3 - 4 around the centre 2, pairs written in mixed directions
  test::write_file(d / "m.json", manifest(R"({"num_joints": 4, "center": 2, "index_base": 1, "edges": [[2, 1], [2, 3], [4, 3]]})",
                               R"({"file": "a.csv", "label": 0, "split": "train"})"));
  imp::import_generic(generic_options(d / "m.json", d / "out"));
  data::Dataset ds(d / "out");
  using Pairs = std::vector<std::pair<int, int>>;
  REQUIRE(ds.meta().layout.inward == Pairs{{0, 1}, {2, 1}, {3, 2}});  // (child, parent), 0-based
  REQUIRE(ds.meta().layout.bone_pairs == Pairs{{0, 1}, {1, 1}, {2, 1}, {3, 2}});  // bone = child - parent
  REQUIRE(ds.meta().layout.center == 1);
  // the dry run prints the edges as oriented, in the manifest's numbering
  auto r = test::run_cli("prepare generic --dry-run --manifest " + (d / "m.json").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Contains("3 edges oriented breadth-first from the centre (child->parent, index_base 1): "
                                  "1->2, 3->2, 4->3"));
}

TEST_CASE("generic skeleton: directed edges must point to the centre - two parents, cycles, bad joints are errors",
          "[unit][generic]") {
  test::TempDir d("gen-directed");
  test::write_file(d / "a.csv", frame4(0) + frame4(1));
  auto error_of = [&](const std::string& skeleton) -> std::string {
    test::write_file(d / "m.json", manifest(skeleton, R"({"file": "a.csv", "label": 0, "split": "train"})"));
    try {
      imp::import_generic(generic_options(d / "m.json", d / "out"));
    } catch (const DataError& e) {
      return e.what();
    }
    return "no error";
  };
  const std::string head = R"({"num_joints": 4, "center": 1, "index_base": 1, )";
  // the chain 1 - 2 - 3 - 4 around the centre 1 with [3, 2] written backwards: joint 2 gets two parents
  auto e = error_of(head + R"("inward_edges": [[2, 1], [2, 3], [4, 3]]})");
  INFO(e);
  REQUIRE_THAT(e, Contains("m.json: skeleton") &&
                      Contains("joint 2 has two parents, 1 (inward_edges[0] = [2, 1]) and 3 (inward_edges[1] = [2, 3])") &&
                      Contains("inward_edges[1] = [2, 3] points away from the centre joint 1 (write [3, 2])"));
  // the centre given a parent: the offending edge is named
  e = error_of(head + R"("inward_edges": [[1, 2], [3, 2], [4, 3]]})");
  REQUIRE_THAT(e, Contains("inward_edges[0] = [1, 2] points away from the centre joint 1") && Contains("write [2, 1]"));
  // cycles, directed and undirected
  e = error_of(head + R"("inward_edges": [[2, 3], [3, 4], [4, 2]]})");
  REQUIRE_THAT(e, Contains("inward_edges[2] = [4, 2] closes a cycle"));
  e = error_of(head + R"("edges": [[1, 2], [2, 3], [3, 1], [4, 1]]})");
  REQUIRE_THAT(e, Contains("edges[2] = [3, 1] closes a cycle"));
  // joints out of range (1-based: 0 and 5 are out)
  e = error_of(head + R"("inward_edges": [[2, 1], [3, 2], [5, 3]]})");
  REQUIRE_THAT(e, Contains("inward_edges[2] = [5, 3] names a joint out of range 1..4"));
  e = error_of(head + R"("edges": [[0, 1]]})");
  REQUIRE_THAT(e, Contains("edges[0] = [0, 1] names a joint out of range 1..4"));
  // the same pair twice, a self edge, a part not connected to the centre, both keys
  e = error_of(head + R"("edges": [[1, 2], [2, 1]]})");
  REQUIRE_THAT(e, Contains("edges[1] = [2, 1] joins the same joints as edges[0] = [1, 2]"));
  e = error_of(head + R"("inward_edges": [[2, 2]]})");
  REQUIRE_THAT(e, Contains("joins joint 2 to itself"));
  e = error_of(head + R"("inward_edges": [[2, 1], [4, 3]]})");
  REQUIRE_THAT(e, Contains("joints 3, 4 are joined by edges but not connected to the centre joint 1"));
  e = error_of(head + R"("inward_edges": [[2, 1]], "edges": [[2, 1]]})");
  REQUIRE_THAT(e, Contains("give only one of 'inward_edges'"));
  // a consistent directed tree still imports as given (4 is a leaf of 2)
  REQUIRE(error_of(head + R"("inward_edges": [[2, 1], [3, 2], [4, 2]]})") == "no error");
}

TEST_CASE("generic frames: a sequence with all-zero frames in the middle keeps its full length", "[unit][generic]") {
  test::TempDir d("gen-frames");
  const std::string zero = "0 0 0 0 0 0 0 0 0 0 0 0\n";
  test::write_file(d / "a.csv", frame4(0) + frame4(1) + zero + zero + frame4(4) + frame4(5));  // a tracking dropout
  test::write_file(d / "b.csv", frame4(0) + frame4(1) + frame4(2));
  test::write_file(d / "m.json", manifest(R"({"num_joints": 4, "center": 1, "index_base": 1, "inward_edges": [[2, 1], [3, 2], [4, 3]]})",
                               R"({"file": "a.csv", "label": 0, "split": "train"},
                                  {"file": "b.csv", "label": 1, "split": "train"})"));
  imp::import_generic(generic_options(d / "m.json", d / "out"));
  data::Dataset ds(d / "out");
  const auto& tr = ds.split("train");
  REQUIRE(ds.meta().max_frames == 6);
  // what the loaders see: Split::frames() (the valid prefix they crop and resample) is the true length
  REQUIRE(tr.frames() == std::vector<std::int32_t>{6, 3});
  const int T = 6, V = 4;
  REQUIRE(tr.sample(0)[(0 * T + 5) * V + 0] == 5.f);  // x of joint 1 in the last frame is there
  REQUIRE(tr.sample(0)[(0 * T + 3) * V + 1] == 0.f);  // the dropout stays zero
  REQUIRE_THAT(test::read_file(d / "out" / "train_samples.tsv"), Contains("a\t0\t0\t0\t6\n"));
}

TEST_CASE("generic split_by: samples in no split are counted and reported, --strict fails", "[smoke][generic]") {
  test::TempDir d("gen-unmatched");
  test::write_file(d / "a.csv", frame4(0) + frame4(1));
  const std::string sk = R"({"num_joints": 4, "center": 1, "index_base": 1, "inward_edges": [[2, 1], [3, 2], [4, 3]]})";
  test::write_file(d / "m.json", manifest(sk,
                               R"({"name": "x1", "file": "a.csv", "label": 0, "subject": 1},
                                  {"name": "x2", "file": "a.csv", "label": 1, "subject": 2},
                                  {"name": "x7", "file": "a.csv", "label": 1, "subject": 7},
                                  {"name": "x3", "file": "a.csv", "label": 0, "subject": 3})",
                               R"("split_by": {"key": "subject", "train": [1], "test": [2]}, )"));
  auto r = test::run_cli("prepare generic --manifest " + (d / "m.json").string() + " --out " + (d / "out").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Contains("wrote " + (d / "out").string() + ": train 1 test 1") &&
                             Contains("samples in no split (2): x3 (subject 3), x7 (subject 7)"));
  data::Dataset ds(d / "out");
  REQUIRE(ds.meta().provenance.at("unmatched_split").at("count") == 2);
  REQUIRE(ds.meta().provenance.at("unmatched_split").at("samples")[0] == "x3 (subject 3)");
  // --strict: an error naming the manifest and the samples, nothing written
  auto s = test::run_cli("prepare generic --strict --manifest " + (d / "m.json").string() + " --out " +
                         (d / "strict").string());
  INFO(s.output);
  REQUIRE(s.code == 1);
  REQUIRE_THAT(s.output, Contains("m.json: 2 sample(s) match no split of split_by") && Contains("x3 (subject 3)") &&
                             Contains("--strict"));
  REQUIRE(!sfs::exists(d / "strict"));
  // every sample in a split: the summary says so
  test::write_file(d / "m2.json", manifest(sk, R"({"name": "x1", "file": "a.csv", "label": 0, "subject": 1})",
                                R"("split_by": {"key": "subject", "train": [1], "test": [2]}, )"));
  auto n = test::run_cli("prepare generic --strict --manifest " + (d / "m2.json").string() + " --out " +
                         (d / "o2").string());
  REQUIRE(n.code == 0);
  REQUIRE_THAT(n.output, Contains("samples in no split: none"));
  // an id in two splits, and two samples with one name, are errors
  test::write_file(d / "m3.json", manifest(sk, R"({"name": "x1", "file": "a.csv", "label": 0, "subject": 1})",
                                R"("split_by": {"key": "subject", "train": [1, 2], "test": [2]}, )"));
  REQUIRE_THROWS_WITH(imp::import_generic(generic_options(d / "m3.json", d / "o3")),
                      Contains("split_by: subject 2 is listed in two splits, 'test' and 'train'"));
  test::write_file(d / "m4.json", manifest(sk, R"({"name": "x1", "file": "a.csv", "label": 0, "split": "train"},
                                       {"name": "x1", "file": "a.csv", "label": 1, "split": "test"})"));
  REQUIRE_THROWS_WITH(imp::import_generic(generic_options(d / "m4.json", d / "o4")),
                      Contains("samples[1]: sample name 'x1' is already used by samples[0]"));
}

TEST_CASE("generic order: a shuffled manifest gives identical output files", "[unit][generic]") {
  test::TempDir d("gen-order");
  const std::string sk = R"({"num_joints": 4, "center": 1, "index_base": 1, "inward_edges": [[2, 1], [3, 2], [4, 3]]})";
  std::vector<std::string> samples;
  for (int i = 0; i < 7; ++i) {
    test::write_file(d / "seq" / fmt::format("q{}.csv", i), frame4(static_cast<float>(i)) + (i % 2 ? frame4(9) : std::string()));
    const std::string split = i == 6 ? R"(, "split": "val")" : "";  // one explicit split besides split_by
    samples.push_back(fmt::format(R"({{"name": "q{}", "file": "seq/q{}.csv", "label": {}, "subject": {}{}}})", i, i,
                                  i % 2, 1 + i % 3, split));
  }
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  const std::string rule = R"("split_by": {"key": "subject", "train": [1, 3], "test": [2]}, )";
  test::write_file(d / "m.json", manifest(sk, join(samples), rule));
  imp::import_generic(generic_options(d / "m.json", d / "a"));
  const std::vector<int> perm = {4, 6, 0, 3, 5, 1, 2};
  std::vector<std::string> shuffled;
  for (int k : perm) shuffled.push_back(samples[k]);
  test::write_file(d / "m.json", manifest(sk, join(shuffled), rule));  // same path: meta.json records it
  imp::import_generic(generic_options(d / "m.json", d / "b"));
  const auto a = tree(d / "a"), b = tree(d / "b");
  REQUIRE(a.size() >= 15);  // meta.json + 3 splits x (data, label, frames, names, samples.tsv)
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    INFO(a[i].first);
    REQUIRE(a[i].first == b[i].first);
    REQUIRE(a[i].second == b[i].second);
  }
  REQUIRE(a.size() == b.size());
  data::Dataset ds(d / "a");
  REQUIRE(ds.split("train").names() == std::vector<std::string>{"q0", "q2", "q3", "q5"});
  REQUIRE(ds.meta().splits[0].name == "train");  // train, the others by name, test
  REQUIRE(ds.meta().splits[1].name == "val");
  REQUIRE(ds.meta().splits[2].name == "test");
}

TEST_CASE("generic 2-D skeletons: the import warns which training options need 3 channels", "[smoke][generic]") {
  test::TempDir d("gen-2d");
  test::write_file(d / "a.csv", "1 2 3 4\n5 6 7 8\n");
  test::write_file(d / "m.json", R"({"name": "flat", "num_classes": 2, "channels": 2,
      "skeleton": {"num_joints": 2, "center": 0, "index_base": 0, "edges": [[0, 1]]},
      "samples": [{"file": "a.csv", "label": 0, "split": "train"}]})");
  auto r = test::run_cli("prepare generic --manifest " + (d / "m.json").string() + " --out " + (d / "out").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Contains("warning: 2-D skeleton (channels 2)") && Contains("data.feeder \"ntu\" (the \"ucla\" feeder") &&
                             Contains("data.random_rot rotates in the x-y plane"));
  REQUIRE(data::Dataset(d / "out").meta().channels == 2);
}

TEST_CASE("generic --dry-run prints what would be imported and writes nothing", "[smoke][generic]") {
  test::TempDir d("gen-dry");
  const auto before = tree(kGenericFixtures);
  auto r = test::run_cli("prepare generic --dry-run --manifest " + (kGenericFixtures / "manifest.json").string() + " --out " +
                         (d / "toy").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Contains("dry run: nothing written (would write " + (d / "toy").string() + ")"));
  REQUIRE_THAT(r.output, Contains("dataset toy: 2 classes, channels 3, persons 1, joints 5, max_frames 4 (the longest sequence)"));
  REQUIRE_THAT(r.output, Contains("skeleton toy5: centre 2, 4 edges as given (child->parent, index_base 1): "
                                  "1->2, 3->2, 4->2, 5->2"));
  REQUIRE_THAT(r.output, Contains("split train: 2 samples; frames min 2 / median 2.5 / max 3\n  per class: wave 1, clap 1\n"
                                  "  persons present: 1 person: 2\n"));
  REQUIRE_THAT(r.output, Contains("split test: 1 samples; frames min 4 / median 4 / max 4"));
  REQUIRE_THAT(r.output, Contains("samples in no split: none") && Contains("skipped files: none"));
  REQUIRE(r.output.find("wrote ") == std::string::npos);
  // nothing written: no output folder, no temporary beside it, the manifest's folder unchanged
  REQUIRE(tree(d.path).empty());
  REQUIRE(sfs::is_empty(d.path));
  REQUIRE(tree(kGenericFixtures) == before);
  // a manifest with samples in no split lists them
  test::TempDir m("gen-dry-m");
  test::write_file(m / "a.csv", frame4(0));
  test::write_file(m / "m.json", manifest(R"({"num_joints": 4, "center": 1, "index_base": 1, "edges": [[2, 1], [3, 2], [4, 3]]})",
                               R"({"name": "in", "file": "a.csv", "label": 0, "subject": 1},
                                  {"name": "out", "file": "a.csv", "label": 0, "subject": 5})",
                               R"("split_by": {"key": "subject", "train": [1]}, )"));
  const auto mbefore = tree(m.path);
  auto u = test::run_cli("prepare generic --dry-run --manifest " + (m / "m.json").string());
  INFO(u.output);
  REQUIRE(u.code == 0);
  REQUIRE_THAT(u.output, Contains("samples in no split (1): out (subject 5)") && Contains("split train: 1 samples"));
  REQUIRE(tree(m.path) == mbefore);
}

TEST_CASE("generic manifest: integers out of range are errors, not conversions", "[unit][generic][hostile]") {
  // found by the generic_manifest fuzz target (corpus/generic_manifest/regress-split-id-out-of-range.json):
  // nlohmann's get<std::vector<int>> of 1.4e20 is undefined behaviour
  test::TempDir d("gen-range");
  test::write_file(d / "a.csv", frame4(0));
  const std::string sk = R"({"num_joints": 4, "center": 1, "index_base": 1, "inward_edges": [[2, 1], [3, 2], [4, 3]]})";
  const std::string samples = R"({"name": "x1", "file": "a.csv", "label": 0, "subject": 1})";
  for (const std::string split : {R"([144444444444444444444])", R"([1e300])", R"([1.5])"}) {
    INFO(split);
    test::write_file(d / "m.json", manifest(sk, samples, R"("split_by": {"key": "subject", "train": )" + split + R"(}, )"));
    REQUIRE_THROWS_WITH(imp::dry_run_generic(generic_options(d / "m.json", d / "out")),
                        Contains("m.json") && Contains("'train' is not an integer in range"));
  }
  test::write_file(d / "m.json", manifest(sk, R"({"name": "x1", "file": "a.csv", "label": 1e19, "subject": 1})"));
  REQUIRE_THROWS_WITH(imp::dry_run_generic(generic_options(d / "m.json", d / "out")), Contains("'label' is not an integer in range"));
  REQUIRE_FALSE(sfs::exists(d / "out"));
}
