// The npz reader and `prepare ntu-npz` on committed fixtures (tools/make_import_fixtures.py).
#include <catch2/catch.hpp>

#include "common/error.h"
#include "data/dataset.h"
#include "data/importers/npz_reader.h"
#include "data/importers/ntu_npz.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;

namespace {
const std::filesystem::path kNpz = std::filesystem::path(__FILE__).parent_path() / "data" / "npz";

float x_value(bool test, int n, int t, int col) { return (test ? 1000.f : 0.f) + n * 100 + t + col / 256.f; }
}  // namespace

TEST_CASE("npz reader: stored and deflated members, header and rows", "[unit][npz]") {
  for (const char* f : {"ntu_stored.npz", "ntu_deflated.npz"}) {
    INFO(f);
    imp::NpzReader z(kNpz / f);
    REQUIRE(z.has("x_train"));
    REQUIRE_FALSE(z.has("nope"));
    auto x = z.open("x_train");
    REQUIRE(x->header().dtype == npy::DType::f32);
    REQUIRE(x->header().shape == std::vector<std::int64_t>{3, 4, 150});
    std::vector<float> row(4 * 150);
    x->read_rows(row.data(), 1);
    x->read_rows(row.data(), 1);
    REQUIRE(row[0] == x_value(false, 1, 0, 0));
    REQUIRE(row[3 * 150 + 149] == x_value(false, 1, 3, 149));
    x->read_rows(row.data(), 1);
    REQUIRE_THROWS_AS(x->read_rows(row.data(), 1), DataError);
    REQUIRE_THROWS_WITH(z.open("nope"), Catch::Contains("no member 'nope.npy'"));
  }
}

TEST_CASE("prepare ntu-npz: labels from one-hot, (N, T, 150) -> (C, T, V, M), stored == deflated", "[unit][npz]") {
  test::TempDir d("npz");
  for (const char* f : {"ntu_stored.npz", "ntu_deflated.npz"}) {
    INFO(f);
    imp::NpzOptions o;
    o.npz = kNpz / f;
    o.out = d / f;
    auto rep = imp::import_ntu_npz(o);
    data::Dataset ds(o.out);
    REQUIRE(ds.meta().num_classes == 60);
    REQUIRE(ds.meta().max_frames == 4);
    REQUIRE(ds.meta().persons == 2);
    REQUIRE(ds.meta().benchmark == "npz");
    const auto& tr = ds.split("train");
    const auto& te = ds.split("test");
    REQUIRE(tr.size() == 3);
    REQUIRE(te.size() == 2);
    REQUIRE(tr.labels() == std::vector<std::int64_t>{0, 7, 14});
    REQUIRE(te.labels() == std::vector<std::int64_t>{5, 12});
    const int T = 4, V = 25, M = 2;
    for (int n = 0; n < 2; ++n)
      for (int t = 0; t < T; ++t)
        for (int m = 0; m < M; ++m)
          for (int v = 0; v < V; ++v)
            for (int c = 0; c < 3; ++c)
              REQUIRE(te.sample(n)[((c * T + t) * V + v) * M + m] == x_value(true, n, t, m * 75 + v * 3 + c));
  }
  REQUIRE(imp::benchmark_from_npz_name("NTU60_CS") == "xsub");
  REQUIRE(imp::benchmark_from_npz_name("NTU60_CV") == "xview");
  REQUIRE(imp::benchmark_from_npz_name("NTU120_CSub") == "xsub");
  REQUIRE(imp::benchmark_from_npz_name("NTU120_CSet") == "xset");
}

TEST_CASE("npz: wrong dtype, fortran order and shape are rejected naming the member", "[unit][npz]") {
  test::TempDir d("npz-bad");
  auto run = [&](const char* f) {
    imp::NpzOptions o;
    o.npz = kNpz / f;
    o.out = d / f;
    imp::import_ntu_npz(o);
  };
  REQUIRE_THROWS_WITH(run("bad_dtype.npz"), Catch::Contains("x_train.npy") && Catch::Contains("int32") &&
                                                Catch::Contains("need float32"));
  REQUIRE_THROWS_WITH(run("fortran_order.npz"), Catch::Contains("x_train.npy") && Catch::Contains("fortran_order"));
  REQUIRE_THROWS_WITH(run("bad_shape.npz"), Catch::Contains("x_train.npy") && Catch::Contains("(3, 4, 149)"));
  REQUIRE_FALSE(std::filesystem::exists(d / "bad_shape.npz" / "meta.json"));
  REQUIRE_THROWS_WITH(run("../ntu/valid.skeleton"), Catch::Contains("cannot open as a zip"));
}
