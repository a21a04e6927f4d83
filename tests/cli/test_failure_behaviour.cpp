// Failure behaviour through the binary (docs/robustness.md): a NaN in the input data is
// named with its sample, a diverging loss stops naming epoch and step, and a write that fails
// (file size limit = a full disk) leaves the previous file intact and no temporary behind.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>

#include <nlohmann/json.hpp>

#include "common/npy.h"
#include "test_util.h"

using namespace ne;
namespace sfs = std::filesystem;

namespace {

const std::string kFailSynth = " --classes 3 --subjects 2 --views 1 --reps 10 --frames 32 --min-length 16 --max-length 32";
const std::string kTrain = " --epochs 1 --batch-size 8 --base-channels 8 --window 16 --threads 1";

std::string make_dataset(const test::TempDir& tmp) {
  const auto ds = (tmp / "ds").string();
  auto r = test::run_cli("synth --out " + ds + " --seed 2 --quiet" + kFailSynth);
  REQUIRE(r.code == 0);
  return ds;
}

int temp_files(const sfs::path& dir) {
  int n = 0;
  for (const auto& e : sfs::recursive_directory_iterator(dir))
    n += e.path().filename().string().find(".tmp-") != std::string::npos;
  return n;
}

// `noiseerasar ARGS` under a file-size limit of `kib` KiB with SIGXFSZ ignored, so that a write past
// the limit fails with EFBIG the way it fails with ENOSPC on a full disk.
test::RunResult run_with_size_limit(int kib, const std::string& args) {
  return test::run_shell("bash -c \"trap '' XFSZ; ulimit -f " + std::to_string(kib) + "; exec " +
                         std::string(NE_BINARY) + " " + args + "\"");
}

}  // namespace

TEST_CASE("failure: a NaN in the training data stops at load, naming the file and the sample", "[smoke][failure]") {
  test::TempDir tmp("ne-fail");
  const auto ds = make_dataset(tmp);
  const auto data = sfs::path(ds) / "train_data.npy";
  std::vector<std::int64_t> shape;
  auto x = npy::load<float>(data, &shape);
  const std::int64_t per = x.size() / shape[0];
  x[5 * per + 3] = std::numeric_limits<float>::quiet_NaN();  // sample 5
  npy::save(data, shape, x.data());
  auto r = test::run_cli("train --dataset " + ds + " --out " + (tmp / "runs").string() + " --name nan" + kTrain);
  INFO(r.output);
  REQUIRE(r.code == 1);
  REQUIRE_THAT(r.output, Catch::Contains("train_data.npy") && Catch::Contains("sample 5 holds a non-finite value"));
  auto info = test::run_cli("info --dataset " + ds + " --check");
  REQUIRE(info.code != 0);
  REQUIRE_THAT(info.output, Catch::Contains("sample 5"));
}

TEST_CASE("failure: a diverging loss stops with epoch and step, non-zero, nothing half-written", "[smoke][failure]") {
  test::TempDir tmp("ne-fail");
  const auto ds = make_dataset(tmp);
  auto r = test::run_cli("train --dataset " + ds + " --out " + (tmp / "runs").string() + " --name boom --lr 1e30" + kTrain);
  INFO(r.output);
  REQUIRE(r.code == 1);
  REQUIRE_THAT(r.output, Catch::Contains("epoch 1 step") && Catch::Contains("the loss is not finite"));
  REQUIRE_FALSE(sfs::exists(tmp / "runs" / "boom" / "expert.pt"));
  REQUIRE(temp_files(tmp.path) == 0);
}

TEST_CASE("failure: --nan-policy stop keeps the last checkpoint, skip-batch skips the batch and finishes", "[smoke][failure]") {
  test::TempDir tmp("ne-fail");
  const auto ds = make_dataset(tmp);
  const auto runs = tmp / "runs";
  const std::string common = " --dataset " + ds + " --out " + runs.string() +
                             " --epochs 2 --batch-size 8 --base-channels 8 --window 16 --threads 1";
  // global step 5 lies in epoch 2 (the 3-class set has 3 or 4 batches per epoch of 8)
  auto stop = test::run_cli("train --name stop --test-nan-at-step 5" + common);
  INFO(stop.output);
  REQUIRE(stop.code == 1);
  REQUIRE_THAT(stop.output, Catch::Contains("epoch 2 step") && Catch::Contains("the loss is not finite") &&
                                Catch::Contains("last good checkpoint"));
  REQUIRE(sfs::exists(runs / "stop" / "state.pt"));  // epoch 1's checkpoint
  REQUIRE_FALSE(sfs::exists(runs / "stop" / "result.json"));
  REQUIRE(temp_files(tmp.path) == 0);
  // that checkpoint is good: resuming without the NaN finishes the run
  auto resumed = test::run_cli("train --name stop --resume" + common);
  INFO(resumed.output);
  REQUIRE(resumed.code == 0);
  REQUIRE(sfs::exists(runs / "stop" / "result.json"));

  auto skip = test::run_cli("train --name skip --test-nan-at-step 5 --nan-policy skip-batch" + common);
  INFO(skip.output);
  REQUIRE(skip.code == 0);
  REQUIRE_THAT(skip.output, Catch::Contains("epoch 2 step") && Catch::Contains("batch skipped"));
  std::ifstream m(runs / "skip" / "metrics.jsonl");
  std::vector<nlohmann::json> lines;
  for (std::string l; std::getline(m, l);) lines.push_back(nlohmann::json::parse(l));
  REQUIRE(lines.size() == 2);
  REQUIRE_FALSE(lines[0].contains("skipped_batches"));
  REQUIRE(lines[1].at("skipped_batches") == 1);
  REQUIRE(std::isfinite(lines[1].at("train_loss").get<double>()));
  const auto res = nlohmann::json::parse(test::read_file(runs / "skip" / "result.json"));
  REQUIRE(res.at("last").at("top1").get<double>() >= 0.0);

  // a batch that is never finite: every batch of epoch 1 skipped -> stop, non-zero
  auto all = test::run_cli("train --name all --lr 1e30 --nan-policy skip-batch" + common);
  INFO(all.output);
  REQUIRE(all.code == 1);
  REQUIRE_THAT(all.output, Catch::Contains("every batch"));
  auto bad = test::run_cli("train --name bad --nan-policy sometimes" + common);
  REQUIRE(bad.code != 0);
  REQUIRE_THAT(bad.output, Catch::Contains("nan_policy") && Catch::Contains("skip-batch"));
}

TEST_CASE("failure: a write that fails (file size limit, as on a full disk) keeps the old file", "[smoke][failure]") {
  test::TempDir tmp("ne-fail");
  const auto ds = make_dataset(tmp);
  const auto data = sfs::path(ds) / "train_data.npy";
  const auto before = test::read_file(data);
  REQUIRE(before.size() > 64 * 1024);
  // rewrite the dataset under a 16 KiB file size limit
  const auto r = run_with_size_limit(16, "synth --out " + ds + " --seed 3 --quiet" + kFailSynth);
  const auto& out = r.output;
  INFO(out);
  REQUIRE(r.code == 1);
  REQUIRE_THAT(out, Catch::Contains(ds));  // the error names the file being written
  REQUIRE(test::read_file(data) == before);           // the previous file is intact
  REQUIRE(temp_files(ds) == 0);             // and no temporary is left
}

TEST_CASE("failure: a checkpoint that cannot be written stops the run, the previous checkpoint intact", "[smoke][failure]") {
  test::TempDir tmp("ne-fail");
  const auto ds = make_dataset(tmp);
  const std::string common = " --dataset " + ds + " --out " + (tmp / "runs").string() +
                             " --name ck --epochs 2 --batch-size 8 --base-channels 8 --window 16 --threads 1 --quiet";
  // epoch 1 checkpointed, then killed inside epoch 2
  auto k = test::run_cli("train" + common + " --abort-after-steps 6");
  REQUIRE(k.code == 128 + 9);
  const auto state = tmp / "runs" / "ck" / "state.pt";
  REQUIRE(sfs::exists(state));
  const auto before = test::read_file(state);
  // resume under a 256 KiB file size limit: the end-of-epoch files (1.5 MB state, 0.4 MB nets) cannot be written
  const auto r = run_with_size_limit(256, "train" + common + " --resume");
  const auto& out = r.output;
  INFO(out);
  REQUIRE(r.code == 1);
  REQUIRE_THAT(out, Catch::Contains((tmp / "runs" / "ck").string()));  // names the file it could not write
  REQUIRE(test::read_file(state) == before);                                      // the epoch-1 checkpoint is untouched
  REQUIRE(temp_files(tmp.path) == 0);
  // with room again, the same command finishes the run from that checkpoint
  auto again = test::run_cli("train" + common + " --resume");
  INFO(again.output);
  REQUIRE(again.code == 0);
  REQUIRE(sfs::exists(tmp / "runs" / "ck" / "result.json"));
}

TEST_CASE("failure: an unwritable run directory is a clear error, its checkpoint intact", "[smoke][failure]") {
  test::TempDir tmp("ne-fail");
  const auto ds = make_dataset(tmp);
  const auto run = tmp / "runs" / "ro";
  const std::string common = " --dataset " + ds + " --out " + (tmp / "runs").string() +
                             " --name ro --epochs 2 --batch-size 8 --base-channels 8 --window 16 --threads 1 --quiet";
  auto k = test::run_cli("train" + common + " --abort-after-steps 5");  // epoch 1 checkpointed, killed in epoch 2
  REQUIRE(k.code == 128 + 9);
  const auto before = test::read_file(run / "state.pt");
  // r-x for everyone; root ignores permissions, so the resume then runs as user nobody (setpriv)
  using P = sfs::perms;
  sfs::permissions(run, P::owner_read | P::owner_exec | P::group_read | P::group_exec | P::others_read | P::others_exec);
  std::string as = "";
  if (::geteuid() == 0) {
    if (test::run_shell("command -v setpriv").code != 0) {
      sfs::permissions(run, P::owner_all, sfs::perm_options::add);
      WARN("skipped: running as root without setpriv, a read-only directory cannot be made");
      return;
    }
    as = "setpriv --reuid=65534 --regid=65534 --clear-groups ";
  }
  const auto r = test::run_shell(as + std::string(NE_BINARY) + " train" + common + " --resume");
  sfs::permissions(run, P::owner_all, sfs::perm_options::add);
  INFO(r.output);
  REQUIRE(r.code == 1);
  REQUIRE_THAT(r.output, Catch::Contains(run.string()) && Catch::Contains("Permission denied"));
  REQUIRE(test::read_file(run / "state.pt") == before);
  REQUIRE(temp_files(tmp.path) == 0);
  auto again = test::run_cli("train" + common + " --resume");  // writable again: the run finishes
  INFO(again.output);
  REQUIRE(again.code == 0);
}

TEST_CASE("failure: bench --grad-error names a missing argument, a batch of the wrong shape and one with a NaN",
          "[smoke][failure]") {
  test::TempDir tmp("ne-grad-error");
  auto r = test::run_cli("bench --grad-error nope.pt");
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains("needs --input X.npy and --labels Y.npy"));
  const auto x2 = (tmp.path / "x2.npy").string(), y = (tmp.path / "y.npy").string();
  std::vector<float> flat(4 * 3, 0.5f);
  npy::save(x2, {4, 3}, flat.data());
  std::vector<std::int64_t> labels = {0, 1, 0, 1};
  npy::save(y, {4}, labels.data());
  r = test::run_cli("bench --grad-error nope.pt --input " + x2 + " --labels " + y);
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains(x2) && Catch::Contains("(N, C, T, V, M), got 2 dimensions"));
  const auto xn = (tmp.path / "xn.npy").string();
  std::vector<float> five(4 * 3 * 2 * 2 * 1, 0.5f);
  five[7] = std::numeric_limits<float>::quiet_NaN();
  npy::save(xn, {4, 3, 2, 2, 1}, five.data());
  r = test::run_cli("bench --grad-error nope.pt --input " + xn + " --labels " + y);
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains(xn) && Catch::Contains("NaN or Inf"));
}
