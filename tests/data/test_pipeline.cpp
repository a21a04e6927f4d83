#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <fstream>

#include "common/error.h"
#include "common/npy.h"
#include "data/augment.h"
#include "data/dataset.h"
#include "data/features.h"
#include "data/frames.h"
#include "data/loader.h"
#include "data/synth.h"
#include "data/ucla_feeder.h"
#include "test_util.h"

using namespace ne;
using namespace ne::data;

namespace {
// Tiny synthetic dataset written once per test binary.
const std::filesystem::path& tiny_dataset() {
  static test::TempDir dir("ne-data");
  static bool made = false;
  if (!made) {
    SynthOptions o;
    o.classes = 4;
    o.subjects = 2;
    o.views = 2;
    o.reps = 2;
    o.max_frames = 60;
    o.min_length = 20;
    o.max_length = 60;
    write_synth_dataset(o, dir.path / "ds");
    made = true;
  }
  static auto p = dir.path / "ds";
  return p;
}
}  // namespace

TEST_CASE("bone = joint[v1] - joint[v2] over the NTU pairs, joint 21's bone is zero", "[unit][features]") {
  auto layout = ntu25_layout();
  auto x = torch::randn({2, 3, 5, 25, 2});
  auto b = to_bone(x, layout);
  // bone of joint 4 (1-based) = joint 4 - joint 3
  REQUIRE(torch::allclose(b.select(3, 3), x.select(3, 3) - x.select(3, 2)));
  // bone of joint 1 = joint 1 - joint 2
  REQUIRE(torch::allclose(b.select(3, 0), x.select(3, 0) - x.select(3, 1)));
  REQUIRE(b.select(3, 20).abs().max().item<float>() == 0.f);
  // the hand tip 22 pairs with the thumb 23
  REQUIRE(torch::allclose(b.select(3, 21), x.select(3, 21) - x.select(3, 22)));
}

TEST_CASE("motion: frame differences with the last frame zero", "[unit][features]") {
  auto x = torch::arange(2 * 3 * 4 * 2 * 1, torch::kFloat).view({2, 3, 4, 2, 1}).pow(2);
  auto m = to_motion(x);
  REQUIRE(torch::allclose(m.narrow(2, 0, 3), x.narrow(2, 1, 3) - x.narrow(2, 0, 3)));
  REQUIRE(m.select(2, 3).abs().max().item<float>() == 0.f);
  auto bm = make_modality(torch::randn({1, 3, 6, 25, 2}), Modality::bone_motion, ntu25_layout());
  REQUIRE(bm.select(2, 5).abs().max().item<float>() == 0.f);
  REQUIRE_THROWS_AS(parse_modality("skeleton"), ConfigError);
  REQUIRE(parse_modality("bm") == Modality::bone_motion);
}

TEST_CASE("test-time crop keeps the centre 95%, train crop respects min length and bounds", "[unit][augment]") {
  Rng rng(1);
  auto plan = plan_crop({100, 40, 300}, false, 0.5, 1.0, 0.95, 64, rng);
  REQUIRE(plan.start == std::vector<std::int64_t>{2, 1, 7});  // int((1 - 0.95) * valid / 2)
  REQUIRE(plan.length == std::vector<std::int64_t>{96, 38, 286});
  for (int k = 0; k < 200; ++k) {
    auto p = plan_crop({120, 50}, true, 0.5, 1.0, 0.95, 64, rng);
    REQUIRE(p.length[0] >= 64);
    REQUIRE(p.length[0] <= 120);
    REQUIRE(p.start[0] + p.length[0] <= 120);
    REQUIRE(p.length[1] == 50);  // shorter than the minimum crop: keeps all valid frames
    REQUIRE(p.start[1] == 0);
  }
  // a long sequence: length = min(max(floor(v * p), 64), v) with p ~ U[0.5, 1], so v = 300 gives
  // lengths spread over [150, 300] (mean 225) and starts over [0, v - length]
  std::int64_t lo = 1000, hi = 0, start_hi = 0;
  double mean = 0;
  const int draws = 2000;
  for (int k = 0; k < draws; ++k) {
    auto p = plan_crop({300}, true, 0.5, 1.0, 0.95, 64, rng);
    REQUIRE(p.length[0] >= 150);
    REQUIRE(p.length[0] <= 300);
    REQUIRE(p.start[0] >= 0);
    REQUIRE(p.start[0] + p.length[0] <= 300);
    lo = std::min(lo, p.length[0]);
    hi = std::max(hi, p.length[0]);
    start_hi = std::max(start_hi, p.start[0]);
    mean += static_cast<double>(p.length[0]) / draws;
  }
  REQUIRE(lo <= 152);
  REQUIRE(hi >= 298);
  REQUIRE(start_hi >= 120);
  REQUIRE(mean == Approx(224.75).margin(3.0));  // E[floor(300 p)], sd of the mean ~1
}

TEST_CASE("crop_resize is F.interpolate(bilinear, align_corners=False) along time", "[unit][augment]") {
  // a linear ramp is resampled exactly at the half-pixel centres
  auto x = torch::arange(10, torch::kFloat).view({1, 1, 10, 1, 1});
  CropPlan plan{{2}, {4}};  // frames 2..5 = values 2,3,4,5
  auto up = crop_resize(x, plan, 8).flatten();
  // src = 0.5*(j+0.5)-0.5, clamped at 0: 0, .25, .75, 1.25, 1.75, 2.25, 2.75, 3 (clamped top)
  std::vector<float> want = {2.f, 2.25f, 2.75f, 3.25f, 3.75f, 4.25f, 4.75f, 5.f};
  for (int j = 0; j < 8; ++j) REQUIRE(up[j].item<float>() == Approx(want[j]));
  // downsampling 4 -> 2: src = 2*(j+0.5)-0.5 = 0.5, 2.5
  auto down = crop_resize(x, plan, 2).flatten();
  REQUIRE(down[0].item<float>() == Approx(2.5f));
  REQUIRE(down[1].item<float>() == Approx(4.5f));
  // identity when the crop already has the window length
  auto y = torch::randn({3, 3, 16, 25, 2});
  REQUIRE(torch::allclose(crop_resize(y, CropPlan{{0, 0, 0}, {16, 16, 16}}, 16), y));
}

TEST_CASE("random rotation is Rz*Ry*Rx, orthonormal, keeps zero persons zero", "[unit][augment]") {
  auto R = rotation_matrix(0.1, -0.2, 0.3);
  REQUIRE(torch::allclose(R.matmul(R.t()), torch::eye(3), 1e-5, 1e-6));
  // Rx in the reference convention: rows (1,0,0), (0,c,s), (0,-s,c)
  auto Rx = rotation_matrix(0.3, 0, 0);
  REQUIRE(Rx[1][2].item<float>() == Approx(std::sin(0.3)));
  auto x = torch::randn({4, 3, 8, 25, 2});
  x.select(4, 1).zero_();
  Rng rng(3);
  auto r = random_rotate(x, 0.3, rng);
  REQUIRE(r.select(4, 1).abs().max().item<float>() == 0.f);
  // norms of xyz vectors are preserved
  REQUIRE(torch::allclose(r.norm(2, 1), x.norm(2, 1), 1e-4, 1e-5));
  // R = Rz(az) Ry(ay) Rx(ax) with the reference's sign conventions, built explicitly
  const double ax = 0.1, ay = -0.2, az = 0.3;
  auto rx = torch::tensor({1., 0., 0., 0., std::cos(ax), std::sin(ax), 0., -std::sin(ax), std::cos(ax)}).view({3, 3});
  auto ry = torch::tensor({std::cos(ay), 0., -std::sin(ay), 0., 1., 0., std::sin(ay), 0., std::cos(ay)}).view({3, 3});
  auto rz = torch::tensor({std::cos(az), std::sin(az), 0., -std::sin(az), std::cos(az), 0., 0., 0., 1.}).view({3, 3});
  REQUIRE(torch::allclose(R, rz.matmul(ry).matmul(rx).to(torch::kFloat), 1e-5, 1e-6));
  // the random angles: rotate the basis vectors (frame t holds e_t) and recover each sample's
  // (ax, ay, az) from R[2] = (sin ay, -cos ay sin ax, cos ay cos ax), R[0][0] = cos az cos ay,
  // R[1][0] = -sin az cos ay: every angle lies in [-0.3, 0.3] and the draws span the range
  const int N = 400;
  auto basis = torch::eye(3).view({1, 3, 3, 1, 1}).expand({N, 3, 3, 1, 1}).contiguous();
  Rng rng2(5);
  auto rb = random_rotate(basis, 0.3, rng2).to(torch::kDouble);  // rb[n][i][j] = R_n[i][j]
  double amin[3] = {1, 1, 1}, amax[3] = {-1, -1, -1};
  for (int n = 0; n < N; ++n) {
    auto Rn = rb[n].view({3, 3});
    auto at = [&](int i, int j) { return Rn[i][j].item<double>(); };
    const double a[3] = {std::atan2(-at(2, 1), at(2, 2)), std::asin(at(2, 0)), std::atan2(-at(1, 0), at(0, 0))};
    for (int k = 0; k < 3; ++k) {
      REQUIRE(std::abs(a[k]) <= 0.3 + 1e-4);
      amin[k] = std::min(amin[k], a[k]);
      amax[k] = std::max(amax[k], a[k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    REQUIRE(amin[k] < -0.28);
    REQUIRE(amax[k] > 0.28);
  }
}

TEST_CASE("valid frames follow the feeder rule (non-zero frame sums)", "[unit][data]") {
  std::vector<float> x(3 * 10 * 2 * 1, 0.f);
  for (int c = 0; c < 3; ++c)
    for (int t = 0; t < 6; ++t) x[(c * 10 + t) * 2] = 1.f + t;
  REQUIRE(count_valid_frames(x.data(), 3, 10, 2, 1) == 6);
}

TEST_CASE("loader: shapes, labels, determinism by (seed, epoch), exact mid-epoch resume", "[unit][loader]") {
  Dataset ds(tiny_dataset());
  const auto& train = ds.split("train");
  LoaderOptions o;
  o.batch_size = 3;
  o.window = 16;
  o.modalities = {Modality::joint, Modality::bone, Modality::motion};
  o.seed = 5;
  std::vector<std::int64_t> noisy(train.size(), 1);
  Loader a(train, ds.meta().layout, o, noisy);
  REQUIRE(a.batches_per_epoch() == train.size() / 3);
  a.start_epoch(0);
  std::vector<Batch> first;
  while (auto b = a.next()) first.push_back(*b);
  REQUIRE(static_cast<std::int64_t>(first.size()) == a.batches_per_epoch());
  REQUIRE(first[0].x.size() == 3);
  REQUIRE(first[0].x[0].sizes() == torch::IntArrayRef({3, 3, 16, 25, 2}));
  REQUIRE(first[0].y.eq(1).all().item<bool>());  // the given (noisy) labels
  for (auto& b : first)
    for (std::int64_t k = 0; k < b.index.size(0); ++k)
      REQUIRE(b.y_true[k].item<std::int64_t>() == train.labels()[b.index[k].item<std::int64_t>()]);
  // bone stream computed from the same augmented joints
  REQUIRE(torch::allclose(first[1].x[1], to_bone(first[1].x[0], ds.meta().layout)));
  // every sample exactly once per epoch (N divisible here or drop_last cut)
  std::set<std::int64_t> seen;
  for (auto& b : first)
    for (std::int64_t k = 0; k < b.index.size(0); ++k) seen.insert(b.index[k].item<std::int64_t>());
  REQUIRE(static_cast<std::int64_t>(seen.size()) == a.batches_per_epoch() * 3);
  // resume at batch 2 gives the same batches 2..
  Loader b(train, ds.meta().layout, o, noisy);
  b.start_epoch(0, 2);
  auto r = b.next();
  REQUIRE(r);
  REQUIRE(r->batch_index == 2);
  REQUIRE(torch::equal(r->index, first[2].index));
  REQUIRE(torch::equal(r->x[0], first[2].x[0]));
  // another epoch: another order
  b.start_epoch(1);
  REQUIRE_FALSE(torch::equal(b.next()->index, first[0].index));
}

TEST_CASE("loader without augmentation is deterministic and keeps all samples", "[unit][loader]") {
  Dataset ds(tiny_dataset());
  const auto& test = ds.split("test");
  LoaderOptions o;
  o.batch_size = 5;
  o.window = 20;
  o.augment = false;
  o.shuffle = false;
  o.drop_last = false;
  Loader l(test, ds.meta().layout, o);
  l.start_epoch(0);
  std::int64_t n = 0, expect = 0;
  while (auto b = l.next()) {
    for (std::int64_t k = 0; k < b->index.size(0); ++k) REQUIRE(b->index[k].item<std::int64_t>() == expect++);
    n += b->index.size(0);
  }
  REQUIRE(n == test.size());
}

TEST_CASE("dataset reader rejects wrong shapes, bad labels and NaN with the file named", "[unit][data]") {
  test::TempDir d;
  std::filesystem::copy(tiny_dataset(), d / "ds", std::filesystem::copy_options::recursive);
  auto dir = d / "ds";
  {
    Dataset ok(dir);
    REQUIRE(ok.split("train").size() > 0);
    REQUIRE_THROWS_WITH(ok.split("val"), Catch::Contains("no split 'val'"));
  }
  // wrong shape: a (2, 3) array in place of the data
  std::vector<float> small(6, 0.f);
  npy::save(dir / "test_data.npy", {2, 3}, small.data());
  REQUIRE_THROWS_WITH(Dataset(dir).split("test"), Catch::Contains("test_data.npy") && Catch::Contains("shape"));
  // label out of range
  auto labels = npy::load<std::int64_t>(dir / "train_label.npy");
  labels[0] = 99;
  npy::save(dir / "train_label.npy", labels);
  REQUIRE_THROWS_WITH(Dataset(dir).split("train"), Catch::Contains("train_label.npy") && Catch::Contains("99"));
  // NaN in a sample is reported on access, naming file and sample
  std::filesystem::copy(tiny_dataset() / "train_label.npy", dir / "train_label.npy",
                        std::filesystem::copy_options::overwrite_existing);
  {
    std::vector<std::int64_t> shape;
    auto x = npy::load<float>(dir / "train_data.npy", &shape);
    x[3 * 60 * 25 * 2 + 7] = std::nanf("");
    npy::save(dir / "train_data.npy", shape, x.data());
  }
  Dataset bad(dir);
  std::vector<float> buf(bad.split("train").sample_floats());
  REQUIRE_NOTHROW(bad.split("train").copy_sample(0, buf.data()));
  REQUIRE_THROWS_WITH(bad.split("train").copy_sample(1, buf.data()),
                      Catch::Contains("train_data.npy") && Catch::Contains("sample 1") && Catch::Contains("NaN"));
  // missing meta.json
  std::filesystem::remove(dir / "meta.json");
  REQUIRE_THROWS_WITH(Dataset(dir), Catch::Contains("no meta.json"));
}

TEST_CASE("NW-UCLA feeder: test frames = trunc(linspace), per-axis min-max to [-1, 1]", "[unit][ucla]") {
  const int T = 10, V = 20, M = 1, L = 7, W = 52;
  std::vector<float> src(3 * T * V * M, 0.f);
  for (int c = 0; c < 3; ++c)
    for (int t = 0; t < L; ++t)
      for (int v = 0; v < V; ++v) src[(c * T + t) * V + v] = static_cast<float>(t * 100 + v + c * 7);
  std::vector<float> dst(3 * W * V * M);
  Rng rng(1);
  ucla_transform(src.data(), T, V, M, L, false, W, rng, dst.data());
  // x of joint 0 is affine in t: normalised value = 2 * (100 t) / (100 * 6 + 19) - 1 at frame t
  auto frame_of = [&](int k) {
    double x = dst[(0 * W + k) * V + 0];
    return (x + 1) / 2 * (600 + 19) / 100.0;
  };
  for (int k = 0; k < W; ++k) {
    const int want = k == W - 1 ? L - 1 : static_cast<int>(k * (L - 1) / 51.0);
    REQUIRE(frame_of(k) == Approx(want).margin(1e-4));
  }
  float lo = 1e9f, hi = -1e9f;
  for (int k = 0; k < W; ++k)
    for (int v = 0; v < V; ++v) lo = std::min(lo, dst[(1 * W + k) * V + v]), hi = std::max(hi, dst[(1 * W + k) * V + v]);
  REQUIRE(lo == Approx(-1.f));
  REQUIRE(hi == Approx(1.f));
  // training: frames in temporal order, every value inside [-1, 1]; deterministic for a seed
  std::vector<float> a(dst.size()), b(dst.size());
  Rng r1(5), r2(5);
  ucla_transform(src.data(), T, V, M, L, true, W, r1, a.data());
  ucla_transform(src.data(), T, V, M, L, true, W, r2, b.data());
  REQUIRE(a == b);
  for (float x : a) REQUIRE(std::abs(x) <= 1.0f + 1e-5f);
}

TEST_CASE("NW-UCLA feeder: the random training window is in temporal order", "[unit][ucla]") {
  // p(t, v) = (t + 1) * base_v with base_1 = 0: the centre (joint 1, frame 0) is the origin, so
  // after any rotation and scale every coordinate is (t + 1) times a constant and the per-axis
  // min-max map is affine: each (joint, axis) series must be monotone in the output frame k.
  const int T = 40, V = 20, M = 1, L = 37, W = 52;
  std::vector<float> src(3 * T * V * M, 0.f);
  Rng init(3);
  for (int v = 0; v < V; ++v)
    for (int c = 0; c < 3; ++c) {
      const double b = v == 1 ? 0.0 : init.uniform(0.2, 1.0) * (init.randint(2) ? 1 : -1);
      for (int t = 0; t < L; ++t) src[(c * T + t) * V + v] = static_cast<float>((t + 1) * b);
    }
  std::vector<float> out(3 * W * V * M);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    Rng rng(seed);
    ucla_transform(src.data(), T, V, M, L, true, W, rng, out.data());
    for (int v : {0, 7, 19})
      for (int c = 0; c < 3; ++c) {
        int up = 0, down = 0;
        for (int k = 1; k < W; ++k) {
          const float d = out[(c * W + k) * V + v] - out[(c * W + k - 1) * V + v];
          up += d > 1e-6f, down += d < -1e-6f;
        }
        INFO("seed " << seed << " joint " << v << " axis " << c);
        REQUIRE((up == 0 || down == 0));
        REQUIRE(up + down > 10);  // the window does move through time
      }
  }
}
