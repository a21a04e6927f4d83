// Hostile inputs for the file parsers (tests/fuzz findings and crafted inputs, kept as regression
// tests): absurd counts, negative or overflowing sizes, truncated files, zip members declaring
// huge sizes, deep JSON nesting, non-UTF-8 names. Each must be a DataError naming the file, before
// any allocation sized by the bad number. Torch-free: tools/sanitize.sh also builds this file
// under ASan+UBSan (ne_san_tests).
#include <catch2/catch.hpp>

#include <array>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/npy.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/npz_reader.h"
#include "data/importers/ntu_skeleton.h"
#include "data/importers/nw_ucla.h"
#include "data/meta.h"
#include "test_util.h"

using namespace ne;
namespace imp = ne::data::import;
namespace sfs = std::filesystem;
using Json = nlohmann::json;

namespace {

void write_raw(const sfs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f << bytes;
}

// Runs fn, requiring a DataError whose message holds every part.
template <class Fn>
void require_data_error(Fn&& fn, std::initializer_list<std::string> parts) {
  try {
    fn();
    FAIL("no DataError");
  } catch (const DataError& e) {
    INFO(e.what());
    for (const auto& p : parts) CHECK(std::string(e.what()).find(p) != std::string::npos);
  }
}

// --- a minimal zip writer: members are written as given (a raw deflate stream for method 8),
// with sizes declared in the local and central headers as the test asks.
struct ZipMember {
  std::string name, data;   // data as stored in the archive
  std::uint16_t method = 0; // 0 stored, 8 deflated
  std::uint32_t crc = 0, declared_size = 0;
};
void put16(std::string& s, std::uint32_t v) {
  s += static_cast<char>(v & 0xff);
  s += static_cast<char>((v >> 8) & 0xff);
}
void put32(std::string& s, std::uint32_t v) {
  put16(s, v & 0xffff);
  put16(s, v >> 16);
}
std::uint32_t crc32(const std::string& d) {
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : d) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return ~c;
}
// A deflate stream of one final stored block (valid deflate, no compression library needed).
std::string deflate_stored(const std::string& d) {
  std::string s(1, '\x01');
  put16(s, static_cast<std::uint32_t>(d.size()));
  put16(s, static_cast<std::uint32_t>(~d.size() & 0xffff));
  return s + d;
}
std::string make_zip(const std::vector<ZipMember>& members) {
  std::string out, central;
  for (const auto& m : members) {
    const auto offset = static_cast<std::uint32_t>(out.size());
    auto header = [&](std::string& s, bool local) {
      put32(s, local ? 0x04034b50 : 0x02014b50);
      if (!local) put16(s, 20);
      put16(s, 20), put16(s, 0), put16(s, m.method), put16(s, 0), put16(s, 0);
      put32(s, m.crc), put32(s, static_cast<std::uint32_t>(m.data.size())), put32(s, m.declared_size);
      put16(s, static_cast<std::uint32_t>(m.name.size())), put16(s, 0);
      if (!local) put16(s, 0), put16(s, 0), put16(s, 0), put32(s, 0), put32(s, offset);
      s += m.name;
    };
    header(out, true);
    out += m.data;
    header(central, false);
  }
  const auto cd_offset = static_cast<std::uint32_t>(out.size());
  out += central;
  put32(out, 0x06054b50), put16(out, 0), put16(out, 0);
  put16(out, static_cast<std::uint32_t>(members.size())), put16(out, static_cast<std::uint32_t>(members.size()));
  put32(out, static_cast<std::uint32_t>(central.size())), put32(out, cd_offset), put16(out, 0);
  return out;
}
std::string npy_bytes(const std::string& descr, const std::string& shape, std::size_t body) {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  dict += std::string((64 - (10 + dict.size() + 1) % 64) % 64, ' ') + "\n";
  std::string out("\x93NUMPY\x01\x00", 8);
  put16(out, static_cast<std::uint32_t>(dict.size()));
  return out + dict + std::string(body, '\x01');
}

// One NTU body block for body `id` with 25 joints at (x, 0, 0).
std::string ntu_body(int id, int x) {
  std::string s = std::to_string(id) + " 0 1 1 1 1 0 0.1 0.1 2\n25\n";
  for (int j = 0; j < 25; ++j) s += std::to_string(x + j) + " 0 0 0 0 0 0 0 0 0 0 2\n";
  return s;
}

}  // namespace

// ---------------------------------------------------------------- NTU .skeleton text

TEST_CASE("hostile ntu: counts beyond int64, negative counts and truncation are DataErrors", "[unit][hostile]") {
  require_data_error([] { imp::parse_ntu_skeleton("99999999999999999999999\n", "x", "big.skeleton"); },
                     {"big.skeleton:1", "frame count"});
  require_data_error([] { imp::parse_ntu_skeleton("1\n-3\n", "x", "neg.skeleton"); }, {"neg.skeleton:2", "negative"});
  const std::string body = ntu_body(7, 0);
  std::size_t cut = 0;
  for (int k = 0; k < 5; ++k) cut = body.find('\n', cut) + 1;  // info, joint count, 3 of 25 joints
  require_data_error([&] { imp::parse_ntu_skeleton("1\n1\n" + body.substr(0, cut), "x", "cut.skeleton"); },
                     {"cut.skeleton:8", "unexpected end of file", "joint line"});
  require_data_error([] { imp::parse_ntu_skeleton("1\n1\n7 0 1 1 1 1 0 0.1 0.1 2\n9999999999\n", "x", "j.skeleton"); },
                     {"j.skeleton:4", "joint count"});
  require_data_error([] { imp::parse_ntu_skeleton("1\n100000\n", "x", "b.skeleton"); }, {"b.skeleton:2", "absurd body count"});
}

TEST_CASE("hostile ntu: many short-lived bodyIDs under a large frame count do not reserve F frames each",
          "[unit][hostile]") {
  // 100,000 frames declared (the limit), 40 frames each with a new bodyID, the rest empty: the old
  // parser reserved 100,000 x 75 floats (30 MB) for every bodyID, 1.2 GB here.
  const int F = 100000, bodies = 40;
  std::string text = std::to_string(F) + "\n";
  for (int b = 0; b < bodies; ++b) text += "1\n" + ntu_body(1000 + b, b);
  for (int f = bodies; f < F; ++f) text += "0\n";
  auto s = imp::parse_ntu_skeleton(text, "x", "many.skeleton");
  REQUIRE(s.bodies.size() == static_cast<std::size_t>(bodies));
  std::size_t reserved = 0;
  for (const auto& b : s.bodies) reserved += b.joints.capacity();
  CHECK(reserved * sizeof(float) < std::size_t{64} << 20);
  CHECK(s.valid_frames == bodies);
}

// ---------------------------------------------------------------- npz (zip via libzip)

TEST_CASE("hostile npz: a member declaring a huge uncompressed size is rejected before reading", "[unit][hostile]") {
  test::TempDir d("ne-hostile-npz");
  // x.npy claims 4e9 bytes (and its .npy header agrees) but the archive holds ~200 bytes of it.
  const std::string head = npy_bytes("|u1", "(3999999872,)", 0);
  REQUIRE(head.size() == 128);
  ZipMember m{"x.npy", deflate_stored(head), 8, crc32(head), 4000000000u};
  write_raw(d / "huge.npz", make_zip({m}));
  imp::NpzReader r(d / "huge.npz");
  REQUIRE(r.has("x"));
  require_data_error([&] { r.open("x"); }, {(d / "huge.npz").string(), "x.npy", "4000000000"});
}

TEST_CASE("hostile npz: a .npy member whose shape overflows, truncated and non-zip archives", "[unit][hostile]") {
  test::TempDir d("ne-hostile-npz");
  const std::string wrap = npy_bytes("<f4", "(1125899906842624, 1125899906842624, 16384)", 0);
  write_raw(d / "wrap.npz", make_zip({{"x.npy", wrap, 0, crc32(wrap), static_cast<std::uint32_t>(wrap.size())}}));
  require_data_error([&] { imp::NpzReader(d / "wrap.npz").open("x"); }, {"wrap.npz:x.npy", "absurdly large"});

  const std::string ok = npy_bytes("<f4", "(2, 3)", 24);
  const std::string zip = make_zip({{"x.npy", ok, 0, crc32(ok), static_cast<std::uint32_t>(ok.size())}});
  write_raw(d / "cut.npz", zip.substr(0, zip.size() - 30));
  require_data_error([&] { imp::NpzReader r(d / "cut.npz"); r.open("x"); }, {"cut.npz"});
  write_raw(d / "text.npz", "this is not a zip archive");
  require_data_error([&] { imp::NpzReader r(d / "text.npz"); }, {"text.npz", "cannot open as a zip"});
  // a well-formed archive still reads
  write_raw(d / "ok.npz", zip);
  imp::NpzReader reader(d / "ok.npz");
  auto m = reader.open("x");
  std::vector<float> rows(6);
  m->read_rows(rows.data(), 2);
}

// ---------------------------------------------------------------- NW-UCLA JSON

TEST_CASE("hostile nw-ucla: deep nesting, out-of-range numbers, non-UTF-8 text and names", "[unit][hostile]") {
  test::TempDir d("ne-hostile-ucla");
  const auto p = d / "a01_s01_e00_v01.json";
  // nlohmann parses iteratively, but the error message's dump() (and copies) recurse per level
  write_raw(p, std::string(200000, '['));
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "nested deeper than 512"});
  write_raw(p, "{\"file_name\": \"a01_s01_e00_v01\", \"label\": " + std::string(100000, '[') +
                   std::string(100000, ']') + ", \"skeletons\": []}");
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "nested deeper than 512"});
  write_raw(p, "{\"file_name\": \"a01_s01_e00_v01\", \"label\": \"" + std::string(100000, '[') +
                   "\", \"skeletons\": []}");  // brackets inside a string do not count
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "label"});
  // fuzz_nw_ucla finding: a number beyond double made nlohmann throw out_of_range.406, which
  // read_file did not catch (std::terminate); corpus/nw_ucla/regress-number-overflow.json
  write_raw(p, R"({"file_name": "a01_s01_e00_v01", "label": 1, "skeletons": [[[-0.5938473e892975, 0, 0]]]})");
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "invalid JSON", "number overflow"});
  write_raw(p, R"({"file_name": "a01_s01_e00_v01", "label": 1e300, "skeletons": [[[0, 0, 0]]]})");
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "label"});
  write_raw(p, R"({"file_name": "a01_s01_e00_v01", "label": 4294967297, "skeletons": [[[0, 0, 0]]]})");
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "label"});
  write_raw(p, "{\"file_name\": \"a01_s01_e00_v01\xff\", \"label\": 1, \"skeletons\": []}");
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "invalid JSON"});
  write_raw(p, R"({"file_name": "a01_s01_e00_v01", "label": 1, "skeletons": [[[0, 0, 0]]]})");
  require_data_error([&] { imp::read_ucla_sequence(p); }, {p.string(), "frame 0 has 1 joints"});
  const auto bad_name = d / std::string("a01_s01_e00_v\xff\xfe.json");
  write_raw(bad_name, "{}");
  require_data_error([&] { imp::read_ucla_sequence(bad_name); }, {bad_name.string(), "file name"});
}

// ---------------------------------------------------------------- meta.json

namespace {
Json good_meta() {
  data::DatasetMeta m;
  m.name = "t";
  m.num_classes = 3;
  m.max_frames = 4;
  m.layout = ucla20_layout();
  m.splits = {{"train", 2}};
  return m.to_json();
}
}  // namespace

TEST_CASE("hostile meta: absurd or out-of-range counts and graph indices are DataErrors", "[unit][hostile]") {
  REQUIRE_NOTHROW(data::DatasetMeta::from_json(good_meta(), "meta.json"));
  auto bad = [](auto&& edit, std::initializer_list<std::string> parts) {
    Json j = good_meta();
    edit(j);
    require_data_error([&] { data::DatasetMeta::from_json(j, "m/meta.json"); }, parts);
  };
  bad([](Json& j) { j["num_classes"] = 1e300; }, {"m/meta.json", "num_classes"});
  bad([](Json& j) { j["num_classes"] = 2000000000; }, {"m/meta.json", "num_classes", "absurd"});
  bad([](Json& j) { j["max_frames"] = 2147483647; }, {"m/meta.json", "max_frames"});
  bad([](Json& j) { j["max_frames"] = -5; }, {"m/meta.json", "max_frames"});
  bad([](Json& j) { j["persons"] = 4294967296.0; }, {"m/meta.json", "persons"});
  bad([](Json& j) { j["splits"][0]["count"] = 1e30; }, {"m/meta.json", "count"});
  // graph: a joint count sized allocation, an edge outside it (heap overflow in bones_from_edges
  // before validate() ran), an index that overflows with the 1-based offset
  bad([](Json& j) { j["graph"]["num_joints"] = 2000000000; j["joints"] = 2000000000; j["graph"].erase("bone_pairs"); },
      {"m/meta.json", "num_joints"});
  bad([](Json& j) { j["graph"]["num_joints"] = -1; j["graph"].erase("bone_pairs"); }, {"m/meta.json", "joints"});
  bad([](Json& j) { j["graph"]["inward_edges"] = Json::parse("[[5000, 1]]"); j["graph"].erase("bone_pairs"); },
      {"m/meta.json", "out of range"});
  bad([](Json& j) {
        j["graph"]["index_base"] = 1;
        j["graph"]["inward_edges"] = Json::parse("[[-2147483648, 1]]");
      },
      {"m/meta.json", "inward_edges"});
  bad([](Json& j) { j["graph"]["center"] = 1.5; }, {"m/meta.json", "center"});
  bad([](Json& j) { j["graph"]["inward_edges"] = Json::parse("[[1]]"); }, {"m/meta.json", "inward_edges"});
  bad([](Json& j) { j["graph"]["inward_edges"] = 7; }, {"m/meta.json", "inward_edges"});
}

TEST_CASE("hostile meta: deeply nested meta.json, a number beyond double, a huge sample size", "[unit][hostile]") {
  test::TempDir d("ne-hostile-meta");
  // fuzz_meta finding (corpus/meta/regress-number-overflow.json): out_of_range.406 escaped read_file
  write_raw(d / "meta.json", R"({"format_version": 1, "num_classes": 1111e1111})");
  require_data_error([&] { data::DatasetMeta::load(d.path); }, {"meta.json", "invalid JSON", "number overflow"});
  write_raw(d / "meta.json", "{\"provenance\": " + std::string(100000, '[') + std::string(100000, ']') + "}");
  require_data_error([&] { data::DatasetMeta::load(d.path); }, {"meta.json", "nested deeper than 512"});
  Json j = good_meta();
  j["channels"] = 16, j["max_frames"] = 100000, j["persons"] = 8;
  j["graph"] = ntu25_layout().to_json(), j["joints"] = 25;
  require_data_error([&] { data::DatasetMeta::from_json(j, "m/meta.json"); }, {"m/meta.json", "absurdly large"});
}

// ---------------------------------------------------------------- label files

TEST_CASE("hostile labels: an overflowing label shape and a bad report are DataErrors", "[unit][hostile]") {
  test::TempDir d("ne-hostile-labels");
  data::DatasetMeta meta;
  meta.name = "t";
  meta.num_classes = 3;
  meta.channels = 1;
  meta.max_frames = 2;
  meta.layout = ucla20_layout();
  {
    data::DatasetWriter w(d.path, meta);
    std::vector<float> sample(40, 1.0f);
    w.begin_split("train");
    for (int i = 0; i < 4; ++i) w.add(sample.data(), i % 3);
    w.end_split();
    w.finish();
  }
  sfs::create_directories(d / "labels");
  data::Dataset ds(d.path);
  write_raw(d / "labels" / "wrap.npy", npy_bytes("<i8", "(1125899906842624, 1125899906842624, 16384)", 0));
  require_data_error([&] { ds.noisy_labels("wrap"); }, {"wrap.npy", "absurdly large"});
  write_raw(d / "labels" / "neg.npy", npy_bytes("<i8", "(4,)", 0) + std::string(32, '\xff'));
  require_data_error([&] { ds.noisy_labels("neg"); }, {"neg.npy", "label -1"});
  npy::save<std::int64_t>(d / "labels" / "ok.npy", std::vector<std::int64_t>{0, 1, 2, 0});
  write_raw(d / "labels" / "ok.json", R"({"true_labels_fingerprint": 12})");
  require_data_error([&] { ds.noisy_labels("ok"); }, {"ok.json", "true_labels_fingerprint"});
}
