// `noiseerasar prepare ...` end to end through the binary.
#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>

#include "data/dataset.h"
#include "test_util.h"

using namespace ne;
namespace sfs = std::filesystem;

namespace {
const sfs::path kData = sfs::path(__FILE__).parent_path() / "data";

std::string read_existing(const sfs::path& p) {
  REQUIRE(sfs::is_regular_file(p));
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// The names in a folder, sorted; empty when it does not exist.
std::vector<std::string> entries(const sfs::path& d) {
  std::vector<std::string> v;
  if (sfs::exists(d))
    for (const auto& e : sfs::directory_iterator(d)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

void tiny_stats(const sfs::path& d) {
  sfs::create_directories(d);
  test::write_file(d / "skes_available_name.txt", "S001C001P001R001A001\nS001C002P003R001A002\nS001C003P001R001A003");
  test::write_file(d / "label.txt", "1\n2\n3\n");
  test::write_file(d / "performer.txt", "1\n3\n1\n");
  test::write_file(d / "camera.txt", "1\n2\n3\n");
  test::write_file(d / "setup.txt", "1\n1\n1\n");
  test::write_file(d / "replication.txt", "1\n1\n1\n");
}
}  // namespace

TEST_CASE("prepare ntu: a corrupt file stops the import naming file and line and leaves no folder, --skip-bad lists it", "[smoke][cli][ntu]") {
  test::TempDir d("prep-ntu");
  tiny_stats(d / "stats");
  sfs::create_directories(d / "raw");
  sfs::copy_file(kData / "ntu/valid.skeleton", d / "raw/S001C001P001R001A001.skeleton");
  sfs::copy_file(kData / "ntu/bad_token.skeleton", d / "raw/S001C002P003R001A002.skeleton");
  // S001C003P001R001A003 is listed but absent: a subset is fine.
  const std::string base = "prepare ntu --raw " + (d / "raw").string() + " --stats " + (d / "stats").string();
  auto r = test::run_cli(base + " --out " + (d / "out").string());
  REQUIRE(r.code == 1);
  REQUIRE_THAT(r.output, Catch::Contains("S001C002P003R001A002.skeleton:10: bad token '25O.5' (joint 6, field 4)"));
  // Nothing is left behind: no xsub / xview folder, no temporary folder.
  REQUIRE(entries(d / "out").empty());
  auto ok = test::run_cli(base + " --out " + (d / "out2").string() + " --skip-bad --benchmarks xsub,xview");
  INFO(ok.output);
  REQUIRE(ok.code == 0);
  REQUIRE_THAT(ok.output, Catch::Contains("skipped files (1)") && Catch::Contains("S001C002P003R001A002.skeleton:10:"));
  data::Dataset xsub(d / "out2/xsub");
  REQUIRE(xsub.meta().benchmark == "xsub");
  REQUIRE(xsub.split("train").size() == 1);
  REQUIRE(xsub.split("test").size() == 0);
  REQUIRE(xsub.split("train").names()[0] == "S001C001P001R001A001");
  REQUIRE(read_existing(d / "out2/xsub/test_names.txt").empty());  // the empty split has its (empty) names file
  REQUIRE_THAT(read_existing(d / "out2/xsub/skipped.txt"), Catch::Contains("S001C002P003R001A002.skeleton:10: bad token"));
  data::Dataset xview(d / "out2/xview");
  REQUIRE(xview.split("train").size() == 0);
  REQUIRE(xview.split("test").size() == 1);
  REQUIRE(read_existing(d / "out2/xview/train_names.txt").empty());
  REQUIRE(entries(d / "out2") == std::vector<std::string>{"xsub", "xview"});
  // A failing rerun leaves the complete datasets of the earlier run as they were.
  auto again = test::run_cli(base + " --out " + (d / "out2").string());
  REQUIRE(again.code == 1);
  REQUIRE(entries(d / "out2") == std::vector<std::string>{"xsub", "xview"});
  REQUIRE(data::Dataset(d / "out2/xsub").split("train").names() == std::vector<std::string>{"S001C001P001R001A001"});
  // A successful rerun replaces the folder and keeps its noisy labels.
  sfs::create_directories(d / "out2/xsub/labels");
  test::write_file(d / "out2/xsub/labels/sym20.npy", "x");
  sfs::remove(d / "raw/S001C002P003R001A002.skeleton");
  auto ok2 = test::run_cli(base + " --out " + (d / "out2").string());
  INFO(ok2.output);
  REQUIRE(ok2.code == 0);
  REQUIRE_THAT(ok2.output, Catch::Contains("skipped files: none"));
  REQUIRE_FALSE(sfs::exists(d / "out2/xsub/skipped.txt"));  // the earlier run's list is gone
  REQUIRE(read_existing(d / "out2/xsub/labels/sym20.npy") == "x");
  REQUIRE(entries(d / "out2") == std::vector<std::string>{"xsub", "xview"});
  auto bad = test::run_cli(base + " --out " + (d / "out3").string() + " --benchmarks xset");
  REQUIRE(bad.code == 2);
}

TEST_CASE("prepare ntu: names in samples_with_missing_skeletons.txt are excluded and listed", "[smoke][cli][ntu]") {
  test::TempDir d("prep-ntu-missing");
  tiny_stats(d / "stats");
  test::write_file(d / "stats/samples_with_missing_skeletons.txt", "S001C002P005R002A008\r\nS001C002P003R001A002\r\n");
  sfs::create_directories(d / "raw");
  sfs::copy_file(kData / "ntu/valid.skeleton", d / "raw/S001C001P001R001A001.skeleton");
  sfs::copy_file(kData / "ntu/valid.skeleton", d / "raw/S001C002P003R001A002.skeleton");
  auto r = test::run_cli("prepare ntu --raw " + (d / "raw").string() + " --stats " + (d / "stats").string() +
                         " --out " + (d / "out").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE_THAT(r.output, Catch::Contains("excluded by the missing-skeleton list (1): S001C002P003R001A002\n"));
  REQUIRE_THAT(r.output, Catch::Contains("(1 excluded by the missing-skeleton list), 1 found in"));
  REQUIRE_THAT(r.output, Catch::Contains("xsub: train 1 test 0") && Catch::Contains("xview: train 0 test 1"));
  data::Dataset xsub(d / "out/xsub"), xview(d / "out/xview");
  REQUIRE(xsub.split("train").names() == std::vector<std::string>{"S001C001P001R001A001"});
  REQUIRE(xsub.split("test").size() == 0);  // P003 (test) was the excluded one
  REQUIRE(read_existing(d / "out/xsub/test_names.txt").empty());
  REQUIRE(xview.split("test").names() == std::vector<std::string>{"S001C001P001R001A001"});
  REQUIRE(read_existing(d / "out/xview/train_names.txt").empty());
}

TEST_CASE("prepare ntu on NTU-120 names: xsub and xset, 120 classes, the official subject and setup splits",
          "[smoke][cli][ntu]") {
  test::TempDir d("prep-ntu120");
  sfs::create_directories(d / "stats");
  // P001, P045, P103 are NTU-120 X-Sub training subjects, P041 is not; X-Set trains on even setups.
  const std::vector<std::string> names = {"S001C001P001R001A001", "S018C001P045R001A061", "S019C002P041R002A100",
                                          "S032C003P103R001A120"};
  test::write_file(d / "stats/skes_available_name.txt", names[0] + "\n" + names[1] + "\n" + names[2] + "\n" + names[3] + "\n");
  test::write_file(d / "stats/label.txt", "1\n61\n100\n120\n");
  test::write_file(d / "stats/performer.txt", "1\n45\n41\n103\n");
  test::write_file(d / "stats/camera.txt", "1\n1\n2\n3\n");
  test::write_file(d / "stats/setup.txt", "1\n18\n19\n32\n");
  test::write_file(d / "stats/replication.txt", "1\n1\n2\n1\n");
  sfs::create_directories(d / "raw");
  for (const auto& n : names) sfs::copy_file(kData / "ntu/valid.skeleton", d / ("raw/" + n + ".skeleton"));
  auto r = test::run_cli("prepare ntu --raw " + (d / "raw").string() + " --stats " + (d / "stats").string() +
                         " --out " + (d / "out").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE(entries(d / "out") == std::vector<std::string>{"xset", "xsub"});
  data::Dataset xsub(d / "out/xsub"), xset(d / "out/xset");
  for (const auto* ds : {&xsub, &xset}) {
    REQUIRE(ds->meta().name == "ntu120");
    REQUIRE(ds->meta().num_classes == 120);
  }
  REQUIRE(xsub.meta().benchmark == "xsub");
  REQUIRE(xset.meta().benchmark == "xset");
  // X-Sub: in the order of the training-subject list (1, 45, 103); the test side is P041.
  REQUIRE(xsub.split("train").names() == std::vector<std::string>{names[0], names[1], names[3]});
  REQUIRE(xsub.split("train").labels() == std::vector<std::int64_t>{0, 60, 119});
  REQUIRE(xsub.split("test").names() == std::vector<std::string>{names[2]});
  REQUIRE(xsub.split("test").labels() == std::vector<std::int64_t>{99});
  // X-Set: even setups 18, 32 train; odd setups 1, 19 test.
  REQUIRE(xset.split("train").names() == std::vector<std::string>{names[1], names[3]});
  REQUIRE(xset.split("test").names() == std::vector<std::string>{names[0], names[2]});
  // NTU-120's --pad auto copies actor 1 into the empty second person.
  const float* s = xset.split("train").sample(0);
  REQUIRE(s[0] != 0.f);  // x of joint 1, frame 1 (joint 2 is the centre)
  for (int k = 0; k < 3 * 300 * 25 * 2; k += 2) REQUIRE(s[k + 1] == s[k]);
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
