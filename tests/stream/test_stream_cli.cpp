// `noiseerasar stream` against the evaluation path: a test sequence fed as JSON lines gives, per
// window, the label, scores and probabilities `eval` gives for the same frames as a dataset
// sample (its scores.npy row, and their softmax), to 1e-5: a classifier of each feeder and
// modality kind, and a three-expert CM-MoE. Sliding windows are checked against `eval` on a
// dataset made of those windows. Tiny data and models (1 epoch, width 8), seconds.
#include <catch2/catch.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <fstream>
#include <sstream>

#include "common/npy.h"
#include "data/dataset.h"
#include "test_util.h"

using namespace ne;
namespace sfs = std::filesystem;

namespace {

const std::string kSynth = "--classes 3 --subjects 2 --views 1 --reps 4 --frames 32 --min-length 20 --max-length 32 --seed 4";
const std::string kTrain = " --epochs 1 --batch-size 8 --base-channels 8 --window 16 --threads 1 --quiet";

// frames [t0, t1) of split sample i as JSON lines ("persons"), 9 significant digits (exact floats)
std::string sample_lines(const data::Split& sp, std::int64_t i, int t0, int t1) {
  const auto& sh = sp.array().shape();  // (N, C, T, V, M)
  const int C = sh[1], T = sh[2], V = sh[3], M = sh[4];
  std::vector<float> x(sp.sample_floats());
  sp.copy_sample(i, x.data());
  std::string out;
  for (int t = t0; t < t1; ++t) {
    out += fmt::format("{{\"frame\": {}, \"persons\": [", t);
    for (int m = 0; m < M; ++m) {
      out += m ? ", [" : "[";
      for (int v = 0; v < V; ++v) {
        out += v ? ", [" : "[";
        for (int c = 0; c < C; ++c) out += fmt::format("{}{:.9g}", c ? ", " : "", x[((c * T + t) * V + v) * M + m]);
        out += "]";
      }
      out += "]";
    }
    out += "]}\n";
  }
  return out;
}

std::vector<nlohmann::json> stream_lines(const std::string& args, const std::string& input, const sfs::path& dir) {
  const auto in = dir / "in.jsonl", out = dir / "out.jsonl";
  std::ofstream(in) << input;
  const auto r = test::run_shell(std::string(NE_BINARY) + " stream " + args + " --quiet --input " + in.string() + " > " +
                                 out.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  std::ifstream f(out);
  std::vector<nlohmann::json> js;
  for (std::string l; std::getline(f, l);) js.push_back(nlohmann::json::parse(l));
  return js;
}

// eval's scores (scores.npy: logits) of each sample of the split
std::vector<std::vector<double>> eval_scores(const std::string& args, const sfs::path& dir) {
  const auto r = test::run_cli("eval " + args + " --threads 1 --quiet --eval-out " + (dir / "ev").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  std::vector<std::int64_t> shape;
  const auto s = npy::load<float>(dir / "ev" / "scores.npy", &shape);
  std::vector<std::vector<double>> y(shape[0]);
  for (std::int64_t i = 0; i < shape[0]; ++i) y[i].assign(s.begin() + i * shape[1], s.begin() + (i + 1) * shape[1]);
  return y;
}

// The stream line's scores (--scores) against eval's logits to 1e-5 (relative beyond 1), its
// label against their argmax, and every class's probability (K <= 5: top5 holds them all)
// against their softmax to 1e-5.
void require_same(const nlohmann::json& line, const std::vector<double>& logits) {
  INFO(line.dump());
  const auto& got = line.at("scores");
  REQUIRE(got.size() == logits.size());
  for (std::size_t k = 0; k < logits.size(); ++k)
    REQUIRE(std::fabs(got[k].get<double>() - logits[k]) <= 1e-5 * std::max(1.0, std::fabs(logits[k])));
  const double mx = *std::max_element(logits.begin(), logits.end());
  double z = 0;
  for (double v : logits) z += std::exp(v - mx);
  REQUIRE(line["label"] == std::max_element(logits.begin(), logits.end()) - logits.begin());
  REQUIRE(line["top5"].size() == logits.size());
  for (const auto& e : line["top5"])
    REQUIRE(std::fabs(e[1].get<double>() - std::exp(logits[e[0].get<int>()] - mx) / z) <= 1e-5);
}

std::string train(const std::string& ds, const sfs::path& runs, const std::string& name, const std::string& extra) {
  const auto r = test::run_cli("train --dataset " + ds + " --out " + runs.string() + " --name " + name + kTrain + extra);
  INFO(r.output);
  REQUIRE(r.code == 0);
  return (runs / name / "expert.pt").string();
}

}  // namespace

TEST_CASE("stream: a whole test sequence gives eval's label, scores and probabilities to 1e-5 (classifiers, CM-MoE)",
          "[smoke][stream]") {
  const auto ds = test::synth_dataset(kSynth);
  test::TempDir tmp("ne-stream");
  const data::Dataset d(ds);
  const auto& test_split = d.split("test");
  struct Case {
    std::string name, train_flags, eval_flags;
  };
  const std::vector<Case> cases = {{"joint-ntu", "", ""},
                                   {"bone-ucla", " --modality bone --set data.feeder=ucla", " --modality bone --set data.feeder=ucla"},
                                   {"motion-ntu", " --modality motion", " --modality motion"}};
  std::map<std::string, std::string> ckpt;
  for (const auto& c : cases) {
    INFO(c.name);
    ckpt[c.name] = train(ds, tmp / "runs", c.name, c.train_flags);
    const auto want = eval_scores("--ckpt " + ckpt[c.name] + " --dataset " + ds + " --window 16" + c.eval_flags, tmp.path);
    for (std::int64_t i : {0, 3, 7}) {  // --window 32 holds the sequence; the flush at the end predicts on it
      const auto got = stream_lines("--ckpt " + ckpt[c.name] + " --window 32 --hop 1000 --scores",
                                    sample_lines(test_split, i, 0, test_split.frames()[i]), tmp.path);
      REQUIRE(got.size() == 1);
      REQUIRE(got[0]["frames"] == test_split.frames()[i]);
      REQUIRE(got[0]["name"] == d.meta().class_names[got[0]["label"].get<int>()]);
      require_same(got[0], want[i]);
    }
  }
  // a CM-MoE over the three (joint, bone: another feeder's expert is fine, motion)
  const auto r = test::run_cli("moe --dataset " + ds + " --joint " + ckpt["joint-ntu"] + " --bone " + ckpt["bone-ucla"] +
                               " --motion " + ckpt["motion-ntu"] + " --out " + (tmp / "runs").string() +
                               " --name moe --epochs 1 --batch-size 8 --gate-width 8 --window 16 --threads 1 --quiet");
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto run = tmp / "runs" / "moe";
  const auto want = eval_scores("--moe --ckpt " + (run / "expert.pt").string() + " --dataset " + ds + " --window 16", tmp.path);
  for (std::int64_t i : {1, 5}) {
    const auto got = stream_lines("--moe " + run.string() + " --window 32 --hop 1000 --scores",
                                  sample_lines(test_split, i, 0, test_split.frames()[i]), tmp.path);
    REQUIRE(got.size() == 1);
    require_same(got[0], want[i]);
  }
}

namespace {
// A dataset whose test split holds the windows the stream lines name (frames [frame + 1 - frames,
// frame + 1) of split sample i, at the front of a zero-padded sample), train one copy of sample i.
std::string windows_dataset(const data::Dataset& d, std::int64_t i, const std::vector<nlohmann::json>& lines,
                            const sfs::path& dir) {
  const auto& sp = d.split("test");
  const auto& sh = sp.array().shape();
  const std::int64_t C = sh[1], T = sh[2], VM = sh[3] * sh[4];
  std::vector<float> x(sp.sample_floats()), w(x.size());
  sp.copy_sample(i, x.data());
  data::DatasetWriter wr(dir, d.meta());
  wr.begin_split("train");
  wr.add(x.data(), 0);
  wr.end_split();
  wr.begin_split("test");
  for (const auto& l : lines) {
    const std::int64_t n = l["frame"].get<std::int64_t>() + 1, len = l["frames"].get<std::int64_t>();
    std::fill(w.begin(), w.end(), 0.f);
    for (std::int64_t c = 0; c < C; ++c)
      for (std::int64_t t = 0; t < len; ++t)
        std::copy_n(x.begin() + (c * T + n - len + t) * VM, VM, w.begin() + (c * T + t) * VM);
    wr.add(w.data(), 0);
  }
  wr.end_split();
  wr.finish();
  return dir.string();
}
}  // namespace

TEST_CASE("stream: sliding windows (12 frames, hop 5) give eval's scores on a dataset of those windows",
          "[smoke][stream]") {
  const auto ds = test::synth_dataset(kSynth);
  test::TempDir tmp("ne-stream-win");
  const data::Dataset d(ds);
  const auto& sp = d.split("test");
  std::int64_t i = 0;
  while (sp.frames()[i] < 27) ++i;  // a sequence of >= 27 frames: windows at 12, 17, 22, 27 and the flush
  for (const std::string feeder : {"ntu", "ucla"}) {
    INFO("feeder " << feeder);
    const auto ckpt = train(ds, tmp / "runs", feeder, " --set data.feeder=" + feeder);
    const int L = sp.frames()[i];
    const auto got = stream_lines("--ckpt " + ckpt + " --window 12 --hop 5 --scores", sample_lines(sp, i, 0, L), tmp.path);
    REQUIRE(got.size() == static_cast<std::size_t>((L - 12) / 5 + 1 + ((L - 12) % 5 != 0)));
    REQUIRE(got.back()["frame"] == L - 1);
    for (const auto& g : got) REQUIRE(g["frames"] == 12);
    const auto wds = windows_dataset(d, i, got, tmp / ("windows-" + feeder));
    const auto want = eval_scores("--ckpt " + ckpt + " --dataset " + wds + " --window 16 --set data.feeder=" + feeder,
                                 tmp.path);
    REQUIRE(want.size() == got.size());
    for (std::size_t k = 0; k < got.size(); ++k) require_same(got[k], want[k]);
  }
}

TEST_CASE("stream: bad frames on stderr with their line numbers, the stream goes on, exit 0", "[smoke][stream]") {
  const auto ds = test::synth_dataset(kSynth);
  test::TempDir tmp("ne-stream-bad");
  const data::Dataset d(ds);
  const auto ckpt = train(ds, tmp / "runs", "j", "");
  auto lines = sample_lines(d.split("test"), 0, 0, 10);
  lines.insert(lines.find('\n', lines.find('\n') + 1) + 1, "{\"joints\": [[1, 2, 3]]}\nnot json\n");  // lines 3, 4
  std::ofstream(tmp / "in.jsonl") << lines;
  const auto r = test::run_cli("stream --ckpt " + ckpt + " --window 4 --hop 3 --quiet --input " + (tmp / "in.jsonl").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Catch::Contains("stream: line 3: 1 joints, the model takes 25; skipped") &&
                             Catch::Contains("stream: line 4: not JSON; skipped"));
  // 10 good frames, windows at 4, 7, 10: three lines
  REQUIRE(std::count(r.output.begin(), r.output.end(), '{') == 3);  // one flat object per window
  const auto bad = test::run_cli("stream --ckpt " + ckpt + " --moe x");
  REQUIRE(bad.code == 2);
  REQUIRE_THAT(bad.output, Catch::Contains("exactly one of --checkpoint"));
}

TEST_CASE("bench --stream: p50, p99, mean and windows/s of a classifier and a CM-MoE, and of a checkpoint",
          "[smoke][stream]") {
  const auto r = test::run_cli("bench --stream --json --width 8 --gate-width 8 --window 8 --hop 4 --frames 8 --windows 3 "
                               "--warmup 1");
  INFO(r.output);
  REQUIRE(r.code == 0);
  std::istringstream lines(r.output);
  std::vector<nlohmann::json> js;
  for (std::string l; std::getline(lines, l);)
    if (!l.empty() && l[0] == '{') js.push_back(nlohmann::json::parse(l));
  REQUIRE(js.size() == 2);
  for (const auto& j : js) {
    REQUIRE(j["windows"] == 3);
    REQUIRE(j["threads"] == 1);
    REQUIRE(j["feeder"] == "ucla");
    REQUIRE(j["p50_ms"].get<double>() > 0);
    REQUIRE(j["p99_ms"].get<double>() >= j["p50_ms"].get<double>());
    REQUIRE(j["windows_per_s"].get<double>() == Approx(1000.0 / j["mean_ms"].get<double>()));
  }
  REQUIRE_THAT(js[1]["model"].get<std::string>(), Catch::StartsWith("CM-MoE 3 x ctrgcn width 8"));
  const auto ds = test::synth_dataset(kSynth);
  test::TempDir tmp("ne-stream-bench");
  const auto ckpt = train(ds, tmp / "runs", "j", "");
  const auto c = test::run_cli("bench --stream --ckpt " + ckpt + " --window 8 --hop 4 --windows 2 --warmup 0");
  INFO(c.output);
  REQUIRE(c.code == 0);
  REQUIRE_THAT(c.output, Catch::Contains("checkpoint") && Catch::Contains("p99 ms"));
}
