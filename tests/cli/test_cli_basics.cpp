// The foundation subcommands through the binary: synth, noise, info; help, option errors, exit codes,
// the label files and their report, the test split never touched.
#include <catch2/catch.hpp>

#include <fstream>
#include <iterator>

#include "common/json_util.h"
#include "common/npy.h"
#include "test_util.h"

using namespace ne;
namespace sfs = std::filesystem;

namespace {
std::string slurp(const sfs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void write(const sfs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

// 3 classes x 1 training subject x 1 view x 10 reps = 30 training samples, 30 test samples.
const std::string kSynth = " --classes 3 --subjects 2 --views 1 --reps 10 --frames 32 --min-length 16 --max-length 32";
}  // namespace

TEST_CASE("CLI: help, unknown options and missing inputs give clear one-line errors and exit codes", "[smoke][cli]") {
  auto h = test::run_cli("noise --help");
  REQUIRE(h.code == 0);
  REQUIRE_THAT(h.output, Catch::Contains("--ratio") && Catch::Contains("--type"));
  auto none = test::run_cli("");
  REQUIRE(none.code == 2);
  REQUIRE_THAT(none.output, Catch::Contains("synth") && Catch::Contains("noise") && Catch::Contains("info"));
  auto unk = test::run_cli("synth --frobnicate 3");
  REQUIRE(unk.code == 2);
  REQUIRE_THAT(unk.output, Catch::Contains("frobnicate") && Catch::Contains("valid options: --out"));
  // the subcommand prefix once, then the message
  REQUIRE(unk.output.find("noiseerasar synth: error:") == 0);
  REQUIRE(unk.output.find("noiseerasar synth", 5) == std::string::npos);
  auto sub = test::run_cli("frobnicate");
  REQUIRE(sub.code == 2);
  REQUIRE_THAT(sub.output, Catch::Contains("unknown subcommand 'frobnicate'"));
  auto miss = test::run_cli("info --dataset /nonexistent/ds");
  REQUIRE(miss.code == 1);
  REQUIRE_THAT(miss.output, Catch::Contains("/nonexistent/ds"));
  auto req = test::run_cli("noise --type symmetric --ratio 0.2 --name x");
  REQUIRE(req.code == 2);
  REQUIRE_THAT(req.output, Catch::Contains("--dataset"));
  auto frames = test::run_cli("synth --out /tmp/never --frames 4");
  REQUIRE(frames.code == 2);
  REQUIRE_THAT(frames.output, Catch::Contains("--frames must be >= 8, got 4"));
}

TEST_CASE("CLI: synth, info and noise: label files, report, test split untouched", "[smoke][cli][noise]") {
  test::TempDir d("cli-basics");
  const auto ds = (d / "ds").string();
  auto s = test::run_cli("synth --out " + ds + " --seed 3" + kSynth);
  INFO(s.output);
  REQUIRE(s.code == 0);
  auto info = test::run_cli("info --dataset " + ds);
  INFO(info.output);
  REQUIRE(info.code == 0);
  REQUIRE_THAT(info.output, Catch::Contains("classes") && Catch::Contains("25") && Catch::Contains("train"));
  REQUIRE_THAT(info.output, Catch::Contains("30"));  // split sizes

  const std::string test_labels_before = slurp(d / "ds/test_label.npy");
  const std::string test_data_before = slurp(d / "ds/test_data.npy");
  auto n = test::run_cli("noise --dataset " + ds + " --type symmetric --ratio 0.4 --seed 5 --name sym40 --report");
  INFO(n.output);
  REQUIRE(n.code == 0);
  REQUIRE_THAT(n.output, Catch::Contains("realised noise rate: 0.4000 (12 of 30 labels changed)"));
  REQUIRE_THAT(n.output, Catch::Contains("transition"));
  auto rep = json::read_file(d / "ds/labels/sym40.json");
  REQUIRE(rep["type"] == "symmetric");
  REQUIRE(rep["ratio"] == 0.4);
  REQUIRE(rep["seed"] == 5);
  REQUIRE(rep["flipped"] == 12);  // floor(0.4 * 30)
  REQUIRE(rep["realised_rate"].get<double>() == Approx(0.4));
  REQUIRE(rep["transitions"].size() == 3);
  REQUIRE(rep.contains("true_labels_fingerprint"));
  std::vector<std::int64_t> shape;
  auto noisy = npy::load<std::int64_t>(d / "ds/labels/sym40.npy", &shape);
  auto truth = npy::load<std::int64_t>(d / "ds/train_label.npy");
  REQUIRE(shape == std::vector<std::int64_t>{30});
  int changed = 0;
  std::int64_t diag = 0;
  for (size_t i = 0; i < truth.size(); ++i) changed += noisy[i] != truth[i];
  for (int c = 0; c < 3; ++c) diag += rep["transitions"][c][c].get<std::int64_t>();
  REQUIRE(changed == 12);
  REQUIRE(diag == 18);
  // the test split is never corrupted: refused explicitly, and untouched by the run above
  auto t = test::run_cli("noise --dataset " + ds + " --type symmetric --ratio 0.4 --name bad --split test");
  REQUIRE(t.code == 2);
  REQUIRE_THAT(t.output, Catch::Contains("refusing to corrupt the test split"));
  REQUIRE(!sfs::exists(d / "ds/labels/bad.npy"));
  REQUIRE(slurp(d / "ds/test_label.npy") == test_labels_before);
  REQUIRE(slurp(d / "ds/test_data.npy") == test_data_before);
  // report on the existing file
  auto again = test::run_cli("noise --dataset " + ds + " --report --name sym40");
  REQUIRE(again.code == 0);
  REQUIRE_THAT(again.output, Catch::Contains("12 of 30 labels changed"));
  // a label name that would write a hidden file is refused
  auto dot = test::run_cli("noise --dataset " + ds + " --type symmetric --ratio 0.4 --name ..");
  REQUIRE(dot.code == 2);

  SECTION("asymmetric with a partner map, and bad maps named with their file") {
    write(d / "partners.json", R"({"0": 2, "1": 0, "2": 1})");
    auto a = test::run_cli("noise --dataset " + ds + " --type asymmetric --ratio 0.4 --partner-prob 1 --partners " +
                           (d / "partners.json").string() + " --name asym");
    INFO(a.output);
    REQUIRE(a.code == 0);
    auto ar = json::read_file(d / "ds/labels/asym.json");
    REQUIRE(ar["partners"] == json::Json::array({2, 0, 1}));
    auto an = npy::load<std::int64_t>(d / "ds/labels/asym.npy");
    const int partner[3] = {2, 0, 1};
    for (size_t i = 0; i < truth.size(); ++i)
      if (an[i] != truth[i]) REQUIRE(an[i] == partner[truth[i]]);
    write(d / "bad_key.json", R"({"a": 1})");
    auto bk = test::run_cli("noise --dataset " + ds + " --type asymmetric --ratio 0.4 --partners " +
                            (d / "bad_key.json").string() + " --name x");
    REQUIRE(bk.code == 2);
    REQUIRE_THAT(bk.output, Catch::Contains("bad_key.json") && Catch::Contains("not a 0-based class index"));
    write(d / "bad_val.json", R"({"0": "x"})");
    auto bv = test::run_cli("noise --dataset " + ds + " --type asymmetric --ratio 0.4 --partners " +
                            (d / "bad_val.json").string() + " --name x");
    REQUIRE(bv.code == 2);
    REQUIRE_THAT(bv.output, Catch::Contains("bad_val.json") && Catch::Contains("must be an integer"));
    write(d / "self.json", R"([0, 2, 1])");
    auto sp = test::run_cli("noise --dataset " + ds + " --type asymmetric --ratio 0.4 --partners " +
                            (d / "self.json").string() + " --name x");
    REQUIRE(sp.code == 2);
    REQUIRE_THAT(sp.output, Catch::Contains("class 0 is its own partner"));
    auto sym = test::run_cli("noise --dataset " + ds + " --type symmetric --ratio 0.4 --partners " +
                             (d / "partners.json").string() + " --name x");
    REQUIRE(sym.code == 2);
    REQUIRE_THAT(sym.output, Catch::Contains("--type asymmetric only"));
  }
  SECTION("a label file made from other true labels is refused") {
    auto y = truth;
    std::swap(y[0], y[29]);  // classes 0 and 2: the split's true labels change
    REQUIRE(y != truth);
    npy::save(d / "ds/train_label.npy", y);
    auto st = test::run_cli("noise --dataset " + ds + " --report --name sym40");
    REQUIRE(st.code == 1);
    REQUIRE_THAT(st.output, Catch::Contains("sym40.npy") && Catch::Contains("made from other true labels"));
  }
}
