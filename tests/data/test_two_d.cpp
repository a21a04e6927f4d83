// 2-D skeletons (C = 2, e.g. a generic import of image keypoints): the rotation augmentation
// rotates in the x-y plane; the NW-UCLA feeder (3-D view rotation) refuses them naming the option.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>

#include "common/error.h"
#include "data/augment.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "test_util.h"

using namespace ne;
using namespace ne::data;

namespace {
// A star of 3 joints around joint 0, one person.
DatasetMeta star3_meta(const std::string& name, int channels, int T) {
  DatasetMeta m;
  m.name = name;
  m.num_classes = 2;
  m.channels = channels;
  m.max_frames = T;
  m.persons = 1;
  m.layout.name = "star3";
  m.layout.num_joints = 3;
  m.layout.center = 0;
  m.layout.inward = {{1, 0}, {2, 0}};
  m.layout.bone_pairs = SkeletonLayout::bones_from_edges(3, 0, m.layout.inward);
  return m;
}
// A 2-channel dataset: 3 joints (a star around joint 0), T frames, 1 person, 4 samples.
std::filesystem::path flat_dataset(const test::TempDir& d, int T) {
  const DatasetMeta m = star3_meta("flat", 2, T);
  const auto dir = d.path / "flat";
  DatasetWriter w(dir, m);
  w.begin_split("train");
  std::vector<float> x(2 * T * 3);
  for (int n = 0; n < 4; ++n) {
    for (int c = 0; c < 2; ++c)
      for (int t = 0; t < T; ++t)
        for (int v = 0; v < 3; ++v) x[(c * T + t) * 3 + v] = static_cast<float>(1 + v + c * (t + n) * 0.5);
    w.add(x.data(), n % 2, "s" + std::to_string(n));
  }
  w.end_split();
  w.finish();
  return dir;
}
}  // namespace

TEST_CASE("random rotation of 2-D skeletons is a rotation in the x-y plane", "[unit][augment]") {
  auto x = torch::randn({300, 2, 6, 5, 2});
  x.select(4, 1).zero_();
  Rng rng(7);
  auto r = random_rotate(x, 0.3, rng);
  REQUIRE(r.sizes() == x.sizes());
  REQUIRE(r.select(4, 1).abs().max().item<float>() == 0.f);
  REQUIRE(torch::allclose(r.norm(2, 1), x.norm(2, 1), 1e-4, 1e-5));  // lengths kept
  REQUIRE_FALSE(torch::allclose(r, x));
  // one angle per sample, the same for every point: recover it from the first point
  for (std::int64_t n = 0; n < 300; ++n) {
    const double x0 = x[n][0][0][0][0].item<double>(), y0 = x[n][1][0][0][0].item<double>();
    const double x1 = r[n][0][0][0][0].item<double>(), y1 = r[n][1][0][0][0].item<double>();
    // (x1, y1) = (c x0 + s y0, -s x0 + c y0): a = atan2(s, c)
    const double a = std::atan2(x1 * y0 - y1 * x0, x1 * x0 + y1 * y0);
    REQUIRE(std::abs(a) <= 0.3 + 1e-3);
    const double c = std::cos(a), s = std::sin(a);
    auto expect = torch::stack({c * x[n][0] + s * x[n][1], -s * x[n][0] + c * x[n][1]});
    REQUIRE(torch::allclose(r[n], expect.to(torch::kFloat), 1e-4, 1e-4));
  }
}

TEST_CASE("loader on 2-D skeletons: data.random_rot rotates in the plane, the ucla feeder is refused",
          "[unit][loader]") {
  test::TempDir d("ne-2d");
  Dataset ds(flat_dataset(d, 12));
  const auto& tr = ds.split("train");
  LoaderOptions o;
  o.batch_size = 4;
  o.window = 8;
  o.min_crop = 4;
  o.shuffle = false;
  o.seed = 3;
  Loader rot(tr, ds.meta().layout, o);
  o.random_rot = false;
  Loader plain(tr, ds.meta().layout, o);
  Rng r1(11), r2(11);
  auto a = rot.make_batch({0, 1, 2, 3}, r1, 0).x[0];
  auto b = plain.make_batch({0, 1, 2, 3}, r2, 0).x[0];
  REQUIRE(a.sizes() == torch::IntArrayRef({4, 2, 8, 3, 1}));
  REQUIRE_FALSE(torch::allclose(a, b));                              // rotated (it used to be skipped)
  REQUIRE(torch::allclose(a.norm(2, 1), b.norm(2, 1), 1e-4, 1e-5));  // the same crop, rotated in the plane
  o.feeder = Feeder::ucla;
  REQUIRE_THROWS_AS(Loader(tr, ds.meta().layout, o), ConfigError);
  REQUIRE_THROWS_WITH(Loader(tr, ds.meta().layout, o),
                      Catch::Contains("data.feeder \"ucla\"") && Catch::Contains("needs 3 coordinate channels; split train has 2 channels") &&
                          Catch::Contains("use data.feeder \"ntu\""));
}

TEST_CASE("2-D poses with a score channel (meta coords 2): the rotation turns x, y and leaves the score",
          "[unit][augment]") {
  test::TempDir d("coords");
  DatasetMeta m = star3_meta("pose2d", 3, 8);
  m.coords = 2;
  {
    DatasetWriter w(d.path / "p", m);
    w.begin_split("train");
    std::vector<float> x(3 * 8 * 3);
    for (int n = 0; n < 8; ++n) {
      for (int t = 0; t < 8; ++t)
        for (int v = 0; v < 3; ++v) {
          x[(0 * 8 + t) * 3 + v] = 0.1f * (v + 1) + 0.01f * t;
          x[(1 * 8 + t) * 3 + v] = -0.2f * v + 0.02f * n;
          x[(2 * 8 + t) * 3 + v] = 0.5f + 0.05f * v;  // the score
        }
      w.add(x.data(), n % 2, "s" + std::to_string(n));
    }
    w.end_split();
    w.finish();
  }
  Dataset ds(d.path / "p");
  REQUIRE(ds.meta().coord_channels() == 2);
  REQUIRE(DatasetMeta::load(d.path / "p").coords == 2);  // kept in meta.json
  LoaderOptions o;
  o.batch_size = 8;
  o.window = 8;
  o.min_crop = 8;
  o.p_min = o.p_max = 1.0;
  o.rot_theta = 0.5;
  o.shuffle = false;
  o.coords = ds.meta().coord_channels();
  o.modalities = {Modality::joint};
  o.seed = 5;
  Loader aug(ds.split("train"), ds.meta().layout, o);
  o.random_rot = false;
  Loader plain(ds.split("train"), ds.meta().layout, o);
  aug.start_epoch(0);
  plain.start_epoch(0);
  auto a = aug.next();
  auto p = plain.next();
  REQUIRE((a && p));
  const auto ra = a->x.at(0), rp = p->x.at(0);  // (N, 3, T, V, M)
  REQUIRE(torch::equal(ra.select(1, 2), rp.select(1, 2)));  // the score is untouched
  REQUIRE_FALSE(torch::allclose(ra.slice(1, 0, 2), rp.slice(1, 0, 2)));  // x, y turned
  REQUIRE(torch::allclose(ra.slice(1, 0, 2).norm(2, 1), rp.slice(1, 0, 2).norm(2, 1), 1e-4, 1e-5));  // a rotation
  // the NW-UCLA feeder (3-D view rotation) refuses 2 coordinate channels, naming them
  o.feeder = Feeder::ucla;
  REQUIRE_THROWS_WITH(Loader(ds.split("train"), ds.meta().layout, o), Catch::Contains("3 channels, 2 of them coordinates"));
}
