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

// Runs `noiseerasar <args>`, requires the exit code and that the output contains `text`.
test::RunResult expect(const std::string& args, int code, const std::string& text) {
  auto r = test::run_cli(args);
  INFO("noiseerasar " << args << "\n" << r.output);
  REQUIRE(r.code == code);
  REQUIRE_THAT(r.output, Catch::Contains(text));
  return r;
}

// 3 classes x 1 training subject x 1 view x 10 reps = 30 training samples, 30 test samples.
const std::string kSynth = " --classes 3 --subjects 2 --views 1 --reps 10 --frames 32 --min-length 16 --max-length 32";
}  // namespace

TEST_CASE("CLI: help, unknown options and missing inputs give clear one-line errors and exit codes", "[smoke][cli]") {
  auto h = expect("noise --help", 0, "--ratio");
  REQUIRE_THAT(h.output, Catch::Contains("--type"));
  auto none = expect("", 2, "synth");
  REQUIRE_THAT(none.output, Catch::Contains("noise") && Catch::Contains("info"));
  auto unk = expect("synth --frobnicate 3", 2, "valid options: --out");
  REQUIRE_THAT(unk.output, Catch::Contains("frobnicate"));
  // the subcommand prefix once, then the message
  REQUIRE(unk.output.find("noiseerasar synth: error:") == 0);
  REQUIRE(unk.output.find("noiseerasar synth", 5) == std::string::npos);
  expect("frobnicate", 2, "unknown subcommand 'frobnicate'");
  expect("info --dataset /nonexistent/ds", 1, "/nonexistent/ds");
  expect("noise --type symmetric --ratio 0.2 --name x", 2, "--dataset");
  expect("synth --out /tmp/never --frames 4", 2, "--frames must be >= 8, got 4");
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

  const std::string test_labels_before = test::read_file(d / "ds/test_label.npy");
  const std::string test_data_before = test::read_file(d / "ds/test_data.npy");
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
  expect("noise --dataset " + ds + " --type symmetric --ratio 0.4 --name bad --split test", 2,
         "refusing to corrupt the test split");
  REQUIRE(!sfs::exists(d / "ds/labels/bad.npy"));
  REQUIRE(test::read_file(d / "ds/test_label.npy") == test_labels_before);
  REQUIRE(test::read_file(d / "ds/test_data.npy") == test_data_before);
  // report on the existing file
  auto again = test::run_cli("noise --dataset " + ds + " --report --name sym40");
  REQUIRE(again.code == 0);
  REQUIRE_THAT(again.output, Catch::Contains("12 of 30 labels changed"));
  // a label name that would write a hidden file is refused
  expect("noise --dataset " + ds + " --type symmetric --ratio 0.4 --name ..", 2, "must be a plain file name");

  SECTION("asymmetric with a partner map, and bad maps named with their file") {
    test::write_file(d / "partners.json", R"({"0": 2, "1": 0, "2": 1})");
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
    // bad maps: the error names the file and the problem
    const std::string asym = "noise --dataset " + ds + " --type asymmetric --ratio 0.4 --name x --partners ";
    test::write_file(d / "bad_key.json", R"({"a": 1})");
    auto bk = expect(asym + (d / "bad_key.json").string(), 2, "not a 0-based class index");
    REQUIRE_THAT(bk.output, Catch::Contains("bad_key.json"));
    test::write_file(d / "bad_val.json", R"({"0": "x"})");
    auto bv = expect(asym + (d / "bad_val.json").string(), 2, "must be an integer");
    REQUIRE_THAT(bv.output, Catch::Contains("bad_val.json"));
    test::write_file(d / "self.json", R"([0, 2, 1])");
    expect(asym + (d / "self.json").string(), 2, "class 0 is its own partner");
    expect("noise --dataset " + ds + " --type symmetric --ratio 0.4 --name x --partners " +
               (d / "partners.json").string(),
           2, "--type asymmetric only");
  }
  SECTION("a label file made from other true labels is refused") {
    auto y = truth;
    std::swap(y[0], y[29]);  // classes 0 and 2: the split's true labels change
    REQUIRE(y != truth);
    npy::save(d / "ds/train_label.npy", y);
    auto st = expect("noise --dataset " + ds + " --report --name sym40", 1, "made from other true labels");
    REQUIRE_THAT(st.output, Catch::Contains("sym40.npy"));
  }
}

TEST_CASE("CLI: --dump-config prints the resolved config and exits before any work (train, moe, select, eval)",
          "[smoke][cli]") {
  test::TempDir d("cli-dump-config");
  const auto runs = d / "runs";
  const std::string common = " --dataset " + (d / "no-dataset-needed").string() + " --out " + runs.string() +
                             " --set optim.lr=0.025 --epochs 3 --dump-config";
  auto parse = [](const test::RunResult& r) {
    INFO(r.output);
    REQUIRE(r.code == 0);
    return nlohmann::json::parse(r.output.substr(r.output.find('{')));
  };
  auto t = parse(test::run_cli("train --method coteach --modality bone" + common));
  REQUIRE(t["optim"]["lr"].get<double>() == 0.025);
  REQUIRE(t["epochs"].get<int>() == 3);
  REQUIRE(t["method"]["name"] == "coteach");
  auto m = parse(test::run_cli("moe --joint j.pt --bone b.pt --motion m.pt --clean c.npy --unfreeze-experts --fuse probs"
                               " --gate-width 8 --forget-rate 0.2" + common));
  REQUIRE(m["optim"]["lr"].get<double>() == 0.025);
  REQUIRE(m["moe"]["bone"] == "b.pt");
  REQUIRE(m["moe"]["clean"] == "c.npy");
  REQUIRE(m["moe"]["unfreeze_experts"].get<bool>());
  REQUIRE(m["moe"]["fuse"] == "probs");
  REQUIRE(m["moe"]["gate_base_channels"].get<int>() == 8);
  REQUIRE(m["moe"]["forget_rate"].get<double>() == 0.2);  // small-loss fine-tuning
  const auto bad = test::run_cli("moe --joint j.pt --forget-rate auto" + common);
  CHECK(bad.code != 0);
  CHECK_THAT(bad.output, Catch::Contains("moe --forget-rate takes a number"));
  auto s = parse(test::run_cli("select --joint j.pt --motion m.pt --keep 0.3 --select-out " + (d / "sel").string() + common));
  REQUIRE(s["select"]["experts"].size() == 2);
  REQUIRE(s["select"]["experts"]["motion"] == "m.pt");
  REQUIRE(s["select"]["keep"].get<double>() == 0.3);
  REQUIRE_FALSE(s["select"]["per_class"].get<bool>());
  auto sp = parse(test::run_cli("select --joint j.pt --per-class --select-out " + (d / "sel").string() + common));
  REQUIRE(sp["select"]["per_class"].get<bool>());
  REQUIRE(sp["select"]["keep"].get<double>() < 0);  // unset: 1 - the label file's noise ratio at run time
  auto e = parse(test::run_cli("eval --ckpt x.pt" + common));
  REQUIRE(e["epochs"].get<int>() == 3);
  // nothing was trained, selected or written
  REQUIRE_FALSE(sfs::exists(runs));
  REQUIRE_FALSE(sfs::exists(d / "sel"));
}
