// `noiseerasar prepare ...` end to end through the binary.
#include <catch2/catch.hpp>

#include <fstream>

#include "data/dataset.h"
#include "test_util.h"

using namespace ne;
namespace sfs = std::filesystem;

namespace {
const sfs::path kData = sfs::path(__FILE__).parent_path() / "data";

void write(const sfs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

void tiny_stats(const sfs::path& d) {
  sfs::create_directories(d);
  write(d / "skes_available_name.txt", "S001C001P001R001A001\nS001C002P003R001A002\nS001C003P001R001A003");
  write(d / "label.txt", "1\n2\n3\n");
  write(d / "performer.txt", "1\n3\n1\n");
  write(d / "camera.txt", "1\n2\n3\n");
  write(d / "setup.txt", "1\n1\n1\n");
  write(d / "replication.txt", "1\n1\n1\n");
}
}  // namespace

TEST_CASE("prepare ntu: a corrupt file stops the import naming file and line, --skip-bad lists it", "[smoke][cli][ntu]") {
  test::TempDir d("prep-ntu");
  tiny_stats(d / "stats");
  sfs::create_directories(d / "raw");
  sfs::copy_file(kData / "ntu/valid.skeleton", d / "raw/S001C001P001R001A001.skeleton");
  sfs::copy_file(kData / "ntu/bad_token.skeleton", d / "raw/S001C002P003R001A002.skeleton");
  // S001C003P001R001A003 is listed but absent: a subset is fine.
  const std::string base = "prepare ntu --raw " + (d / "raw").string() + " --stats " + (d / "stats").string();
  auto r = test::run_cli(base + " --out " + (d / "out").string());
  REQUIRE(r.code == 1);
  REQUIRE_THAT(r.output, Catch::Contains("S001C002P003R001A002.skeleton:10:") && Catch::Contains("bad token"));
  auto ok = test::run_cli(base + " --out " + (d / "out2").string() + " --skip-bad --benchmarks xsub,xview");
  INFO(ok.output);
  REQUIRE(ok.code == 0);
  REQUIRE_THAT(ok.output, Catch::Contains("skipped files (1)") && Catch::Contains("S001C002P003R001A002.skeleton:10:"));
  data::Dataset xsub(d / "out2/xsub");
  REQUIRE(xsub.meta().benchmark == "xsub");
  REQUIRE(xsub.split("train").size() == 1);
  REQUIRE(xsub.split("test").size() == 0);
  REQUIRE(xsub.split("train").names()[0] == "S001C001P001R001A001");
  REQUIRE(sfs::exists(d / "out2/xsub/skipped.txt"));
  data::Dataset xview(d / "out2/xview");
  REQUIRE(xview.split("train").size() == 0);
  REQUIRE(xview.split("test").size() == 1);
  auto bad = test::run_cli(base + " --out " + (d / "out3").string() + " --benchmarks xset");
  REQUIRE(bad.code == 2);
}

TEST_CASE("prepare ntu on the 21 real files: splits, centring, padding", "[smoke][cli][ntu]") {
  if (!test::shared_data_available("ntu-rgbd-60-raw-samples/nturgb+d_skeletons")) {
    WARN("skipped: " NE_SHARED_DATA "/ntu-rgbd-60-raw-samples is absent");
    return;
  }
  test::TempDir d("prep-ntu21");
  const sfs::path S = sfs::path(NE_SHARED_DATA) / "ntu-rgbd-60-raw-samples";
  auto r = test::run_cli("prepare ntu --raw " + (S / "nturgb+d_skeletons").string() + " --stats " +
                         (S / "statistics").string() + " --out " + d.path.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  data::Dataset xsub(d / "xsub"), xview(d / "xview");
  // performers 1, 8, 15 train; 3, 20 test. Cameras 2, 3 train; 1 test.
  REQUIRE(xsub.split("train").size() == 14);
  REQUIRE(xsub.split("test").size() == 7);
  REQUIRE(xview.split("train").size() == 7);
  REQUIRE(xview.split("test").size() == 14);
  const auto& tr = xsub.split("train");
  REQUIRE(tr.names().front() == "S001C001P001R001A001");  // subject 1 first, file order within
  REQUIRE(tr.names().back() == "S003C001P015R001A034");
  const int T = 300, V = 25, M = 2;
  for (std::int64_t i = 0; i < tr.size(); ++i) {
    const float* s = tr.sample(i);
    auto at = [&](int c, int t, int v, int m) { return s[((c * T + t) * V + v) * M + m]; };
    INFO(tr.names()[i]);
    for (int c = 0; c < 3; ++c) REQUIRE(at(c, 0, 1, 0) == 0.f);  // joint 2 of actor 1, first frame
    const int f = tr.frames()[i];
    REQUIRE(f > 0);
    REQUIRE(f < T);
    for (int c = 0; c < 3; ++c) REQUIRE(at(c, f, 0, 0) == 0.f);  // padding after the valid frames
  }
  // Label from the statistics (A050 -> 49), one-actor sequences have a zero second actor.
  for (std::int64_t i = 0; i < tr.size(); ++i)
    if (tr.names()[i] == "S001C001P001R001A050") REQUIRE(tr.labels()[i] == 49);
  for (std::int64_t i = 0; i < tr.size(); ++i)
    if (tr.names()[i] == "S001C001P001R001A001") {
      const float* s = tr.sample(i);
      for (int k = 0; k < 3 * T * V * M; k += M) REQUIRE(s[k + 1] == 0.f);
    }
}
