// The raw NTU .skeleton parser: the 21 real files (skipped when ../shared/data is absent) and one
// committed corrupt fixture per error path.
#include <catch2/catch.hpp>

#include <fstream>
#include <map>
#include <sstream>

#include "common/error.h"
#include "data/importers/ntu_denoise.h"
#include "data/importers/ntu_skeleton.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope

namespace {

const stdfs::path kFixtures = stdfs::path(__FILE__).parent_path() / "data" / "ntu";

std::vector<std::string> text_lines(const stdfs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<std::string> v;
  std::string l;
  while (std::getline(in, l)) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    if (!l.empty()) v.push_back(l);
  }
  return v;
}

std::vector<double> numbers(const std::string& line) {
  std::istringstream ss(line);
  std::vector<double> v;
  double x;
  while (ss >> x) v.push_back(x);
  return v;
}

}  // namespace

TEST_CASE("NTU parser reads all 21 real files: frames, bodies, first and last joint values", "[smoke][ntu]") {
  if (!test::shared_data_available("ntu-rgbd-60-raw-samples/nturgb+d_skeletons")) {
    WARN("skipped: " NE_SHARED_DATA "/ntu-rgbd-60-raw-samples is absent");
    return;
  }
  const stdfs::path dir = stdfs::path(NE_SHARED_DATA) / "ntu-rgbd-60-raw-samples/nturgb+d_skeletons";
  // frames and bodies per frame, from SOURCE.md
  const std::map<std::string, std::pair<int, int>> table = {
      {"S001C001P001R001A001", {103, 1}}, {"S001C001P001R001A002", {158, 1}}, {"S001C001P001R001A003", {104, 1}},
      {"S001C001P001R001A004", {99, 1}},  {"S001C001P001R001A005", {54, 1}},  {"S001C001P001R001A006", {75, 1}},
      {"S001C001P001R001A007", {86, 1}},  {"S001C001P001R001A008", {71, 1}},  {"S001C001P001R001A009", {67, 1}},
      {"S001C001P001R001A010", {69, 1}},  {"S001C001P001R001A011", {82, 1}},  {"S001C001P001R001A050", {74, 2}},
      {"S001C003P008R002A058", {70, 2}},  {"S002C001P003R001A003", {100, 1}}, {"S003C001P015R001A034", {71, 1}},
      {"S004C002P003R001A017", {124, 1}}, {"S017C003P020R002A054", {42, 2}},  {"S017C003P020R002A055", {66, 2}},
      {"S017C003P020R002A056", {80, 2}},  {"S017C003P020R002A057", {76, 2}},  {"S017C003P020R002A058", {65, 2}}};
  int seen = 0;
  for (const auto& [name, fb] : table) {
    INFO(name);
    const stdfs::path file = dir / (name + ".skeleton");
    REQUIRE(stdfs::exists(file));
    auto s = imp::read_ntu_skeleton(file);
    ++seen;
    REQUIRE(s.name == name);
    REQUIRE(s.file_frames == fb.first);
    REQUIRE(s.valid_frames == fb.first);
    REQUIRE(s.dropped.empty());
    REQUIRE(!s.bodies.empty());
    // Body-frames from the text: every body-info line has 10 tokens.
    auto lines = text_lines(file);
    int info_lines = 0;
    for (const auto& l : lines) info_lines += numbers(l).size() == 10;
    int body_frames = 0;
    for (const auto& b : s.bodies) body_frames += b.frames();
    REQUIRE(body_frames == info_lines);
    if (fb.second == 1) REQUIRE(body_frames == fb.first);
    if (name == "S001C001P001R001A050") REQUIRE(body_frames == 2 * fb.first);
    if (fb.second == 2) REQUIRE(s.bodies.size() >= 2);
    if (s.bodies.size() > 1)
      for (const auto& b : s.bodies) REQUIRE(b.motion > 0);
    // First joint line (line 5) = joint 1 of the first body in frame 1.
    auto first = numbers(lines[4]);
    REQUIRE(first.size() == 12);
    CHECK(s.bodies[0].joints[0] == static_cast<float>(first[0]));
    CHECK(s.bodies[0].joints[1] == static_cast<float>(first[1]));
    CHECK(s.bodies[0].joints[2] == static_cast<float>(first[2]));
    // Last line = joint 25 of the last body of the last frame; its body-info line is 26 lines up.
    auto last = numbers(lines.back());
    std::string last_id = lines[lines.size() - 27].substr(0, lines[lines.size() - 27].find(' '));
    const imp::NtuBody* lb = nullptr;
    for (const auto& b : s.bodies)
      if (b.id == last_id) lb = &b;
    REQUIRE(lb != nullptr);
    const float* lj = &lb->joints[lb->joints.size() - 3];
    CHECK(lj[0] == static_cast<float>(last[0]));
    CHECK(lj[1] == static_cast<float>(last[1]));
    CHECK(lj[2] == static_cast<float>(last[2]));
  }
  REQUIRE(seen == 21);
}

TEST_CASE("NTU parser accepts CRLF and LF alike", "[unit][ntu]") {
  auto a = imp::read_ntu_skeleton(kFixtures / "valid.skeleton");
  auto b = imp::read_ntu_skeleton(kFixtures / "valid_lf.skeleton");
  REQUIRE(a.file_frames == 2);
  REQUIRE(a.valid_frames == 2);
  REQUIRE(a.bodies.size() == 1);
  REQUIRE(a.bodies[0].id == "72057594037931101");
  REQUIRE(a.bodies[0].frames() == 2);
  REQUIRE(a.bodies[0].joints == b.bodies[0].joints);
  CHECK(a.bodies[0].joints[3 * 24 + 1] == Approx(0.04 * 24 - 0.5));
}

TEST_CASE("NTU parser: each corrupt file is an error naming the file and line", "[unit][ntu]") {
  struct Case {
    const char* file;
    const char* message;  // after the file path: ":<line>: <problem>", or ": <problem>" without a line
  };
  const Case cases[] = {
      {"bad_token.skeleton", ":10: bad token '25O.5' (joint 6, field 4)"},
      {"truncated.skeleton", ":41: unexpected end of file (truncated?) while expecting a joint line"},
      {"frame_count_mismatch.skeleton", ":30: data after the 1 frames declared on line 1 (frame count mismatch)"},
      {"joint_count.skeleton", ":4: joint count 24 (expected 25)"},
      {"absurd_frames.skeleton", ":1: absurd frame count 1000000000 (limit 100000)"},
      {"absurd_bodies.skeleton", ":2: absurd body count 1000000 in frame 1 (limit 32)"},
      {"body_info_tokens.skeleton",
       ":3: body info line has 3 tokens, expected 10 (bodyID clippedEdges ... trackingState)"},
      {"joint_tokens.skeleton", ":34: joint line has 11 tokens, expected 12"},
      {"count_tokens.skeleton", ":30: expected a body count (one integer), got '1 1'"},
      {"negative_count.skeleton", ":2: negative body count -1"},
      {"bad_body_id.skeleton", ":31: bad bodyID '7205759403793x101'"},
      {"body_info_field.skeleton", ":3: bad token '-0.2.1' (body info field 8)"},
      {"bad_xyz.skeleton", ":6: bad token '-0.46a' (joint 2, field 2)"},
      {"nan_xyz.skeleton", ":5: bad token 'nan' (joint 1, field 1)"},
      {"inf_xyz.skeleton", ":35: bad token '-inf' (joint 3, field 3)"},
      {"dup_body.skeleton",
       ":30: bodyID 72057594037931101 appears twice in frame 1 (frame from line 2, first seen on line 3)"},
      {"dup_body_dropped.skeleton",
       ":31: bodyID 72057594037931101 appears twice in frame 2 (frame from line 3, first seen on line 4)"},
      {"no_bodies.skeleton", ": all 2 frames have no body"},
  };
  for (const auto& c : cases) {
    INFO(c.file);
    const stdfs::path file = kFixtures / c.file;
    REQUIRE_THROWS_AS(imp::read_ntu_skeleton(file), DataError);
    REQUIRE_THROWS_WITH(imp::read_ntu_skeleton(file), file.string() + c.message);
  }
  // The negative-count message names the count without its article, for every count.
  REQUIRE_THROWS_WITH(imp::parse_ntu_skeleton("-3\n", "x", "f.skeleton"), "f.skeleton:1: negative frame count -3");
}

TEST_CASE("NTU denoising: a file with no non-zero frame left is an error naming the file", "[unit][ntu][denoise]") {
  const stdfs::path file = kFixtures / "all_zero.skeleton";
  auto s = imp::read_ntu_skeleton(file);  // parses: 12 frames, two bodies of 12 all-zero frames
  REQUIRE(s.valid_frames == 12);
  REQUIRE(s.bodies.size() == 2);
  REQUIRE_THROWS_AS(imp::ntu_denoise(s, file.string()), DataError);
  REQUIRE_THROWS_WITH(imp::ntu_denoise(s, file.string()), file.string() + ": no non-zero frame left after denoising");
}

TEST_CASE("NTU parser: absurd frame count that the file cannot hold, and frames without bodies", "[unit][ntu]") {
  // 5000 frames declared in a few bytes: rejected before any allocation.
  REQUIRE_THROWS_WITH(imp::parse_ntu_skeleton("5000\n0\n", "x", "mem.skeleton"),
                      Catch::Contains("mem.skeleton:1:") && Catch::Contains("frame count mismatch"));
  // Frames with 0 bodies are dropped and do not advance the valid-frame index.
  std::string text = "3\n0\n";
  auto body = [](float x) {
    std::string s = "1\n7 0 1 1 1 1 0 0 0 2\n25\n";
    for (int j = 0; j < 25; ++j) s += fmt::format("{} 0.5 3 0 0 0 0 0 0 0 0 2\n", x + j);
    return s;
  };
  text += body(1) + body(2);
  auto s = imp::parse_ntu_skeleton(text, "x", "drop.skeleton");
  REQUIRE(s.file_frames == 3);
  REQUIRE(s.valid_frames == 2);
  REQUIRE(s.dropped == std::vector<int>{0});
  REQUIRE(s.bodies.size() == 1);
  REQUIRE(s.bodies[0].start == 0);
  REQUIRE(s.bodies[0].frames() == 2);
  REQUIRE(s.bodies[0].joints[75] == 2.f);
}
