#include <catch2/catch.hpp>

#include <cstring>
#include <fstream>

#include "common/error.h"
#include "common/npy.h"
#include "test_util.h"

using namespace ne;

namespace {
void write_raw(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f << bytes;
}
}  // namespace

TEST_CASE("npy header is numpy's: magic, version 1.0, 64-byte aligned, shape repr", "[unit][npy]") {
  auto h = npy::make_header(npy::DType::f32, {2, 3});
  REQUIRE(h.size() % 64 == 0);
  REQUIRE(h.substr(0, 6) == "\x93NUMPY");
  REQUIRE(h[6] == 1);
  REQUIRE(h.find("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }") != std::string::npos);
  REQUIRE(h.back() == '\n');
  auto h1 = npy::make_header(npy::DType::i64, {7});
  REQUIRE(h1.find("'shape': (7,)") != std::string::npos);
  auto parsed = npy::parse_header(reinterpret_cast<const std::uint8_t*>(h.data()), h.size(), "x");
  REQUIRE(parsed.dtype == npy::DType::f32);
  REQUIRE(parsed.shape == std::vector<std::int64_t>{2, 3});
  REQUIRE(parsed.data_offset == h.size());
}

TEST_CASE("npy save/load round trip keeps dtype, shape and values", "[unit][npy]") {
  test::TempDir d;
  std::vector<float> v = {1.5f, -2.f, 3.25f, 0.f, 1e-7f, 42.f};
  npy::save(d / "a.npy", {2, 3}, v.data());
  std::vector<std::int64_t> shape;
  auto back = npy::load<float>(d / "a.npy", &shape);
  REQUIRE(shape == std::vector<std::int64_t>{2, 3});
  REQUIRE(back == v);
  std::vector<std::int64_t> labels = {0, 5, 3};
  npy::save(d / "l.npy", labels);
  REQUIRE(npy::load<std::int64_t>(d / "l.npy") == labels);
  // wrong dtype is refused, naming the file
  REQUIRE_THROWS_WITH(npy::load<std::int64_t>(d / "a.npy"), Catch::Contains("a.npy") && Catch::Contains("float32"));
}

TEST_CASE("npy reader rejects fortran order, big endian, bad magic, truncation", "[unit][npy]") {
  test::TempDir d;
  auto mk = [&](const std::string& dict, std::size_t payload) {
    std::string s = "\x93NUMPY";
    s += '\x01';
    s += '\x00';
    std::string dd = dict;
    while ((10 + dd.size() + 1) % 64) dd += ' ';
    dd += '\n';
    s += static_cast<char>(dd.size() & 0xff);
    s += static_cast<char>(dd.size() >> 8);
    return s + dd + std::string(payload, '\0');
  };
  write_raw(d / "f.npy", mk("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", 16));
  REQUIRE_THROWS_WITH(npy::MappedArray(d / "f.npy"), Catch::Contains("fortran_order"));
  write_raw(d / "b.npy", mk("{'descr': '>f4', 'fortran_order': False, 'shape': (2, 2), }", 16));
  REQUIRE_THROWS_WITH(npy::MappedArray(d / "b.npy"), Catch::Contains("unsupported dtype"));
  write_raw(d / "t.npy", mk("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 2), }", 16));
  REQUIRE_THROWS_WITH(npy::MappedArray(d / "t.npy"), Catch::Contains("truncated") && Catch::Contains("t.npy"));
  write_raw(d / "m.npy", "PK\x03\x04 not an npy file at all");
  REQUIRE_THROWS_WITH(npy::MappedArray(d / "m.npy"), Catch::Contains("bad magic"));
  REQUIRE_THROWS_WITH(npy::MappedArray(d / "missing.npy"), Catch::Contains("missing.npy"));
  write_raw(d / "ok.npy", mk("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }", 16));
  npy::MappedArray ok(d / "ok.npy");
  REQUIRE(ok.rows() == 2);
  REQUIRE(ok.row_bytes() == 8);
}

TEST_CASE("npy stream writer: open row count is patched, failure leaves no file", "[unit][npy]") {
  test::TempDir d;
  {
    npy::StreamWriter w(d / "s.npy", npy::DType::f32, {npy::StreamWriter::kOpenRows, 3});
    for (int r = 0; r < 5; ++r) {
      float row[3] = {float(r), float(r) + 0.5f, -float(r)};
      w.write_rows(row, 1);
    }
    REQUIRE_FALSE(std::filesystem::exists(d / "s.npy"));  // not visible until commit
    w.commit();
  }
  npy::MappedArray m(d / "s.npy");
  REQUIRE(m.shape() == std::vector<std::int64_t>{5, 3});
  REQUIRE(m.row<float>(4)[1] == 4.5f);
  {
    npy::StreamWriter w(d / "x.npy", npy::DType::f32, {4, 3});
    float row[3] = {1, 2, 3};
    w.write_rows(row, 1);
    REQUIRE_THROWS_WITH(w.commit(), Catch::Contains("1 rows written, 4 declared"));
  }
  REQUIRE_FALSE(std::filesystem::exists(d / "x.npy"));
  for (auto& e : std::filesystem::directory_iterator(d.path))
    REQUIRE(e.path().filename().string().find(".tmp-") == std::string::npos);
}

// Hostile headers (tests/fuzz/fuzz_npy findings and crafted inputs): every one is a DataError
// naming the file, before any allocation or row access sized by the header.
namespace {
std::string npy_with_shape(const std::string& shape, const std::string& descr = "<f4", std::size_t body = 0) {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  dict += std::string((64 - (10 + dict.size() + 1) % 64) % 64, ' ') + "\n";
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(dict.size() & 0xff);
  out += static_cast<char>(dict.size() >> 8);
  return out + dict + std::string(body, '\0');
}
void require_data_error(const std::filesystem::path& p, const std::string& part) {
  try {
    npy::MappedArray m(p);
    FAIL("no error for " << p.string());
  } catch (const DataError& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(p.string()) != std::string::npos);
    CHECK(std::string(e.what()).find(part) != std::string::npos);
  }
}
}  // namespace

TEST_CASE("npy hostile: a dimension beyond int64 is a DataError, not std::out_of_range", "[unit][npy][hostile]") {
  test::TempDir d("ne-npy-hostile");
  write_raw(d / "big.npy", npy_with_shape("(99999999999999999999999,)"));
  require_data_error(d / "big.npy", "dimension out of range");
  auto bytes = npy_with_shape("(99999999999999999999999,)");
  CHECK_THROWS_AS(npy::parse_header(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "x.npy"),
                  DataError);
}

TEST_CASE("npy hostile: an empty array with 2^24+ rows is refused (a reader would loop over them)", "[unit][npy][hostile]") {
  test::TempDir d("ne-npy-hostile");
  write_raw(d / "rows.npy", npy_with_shape("(65555555555, 0)"));  // fuzz_npy's timeout input
  require_data_error(d / "rows.npy", "is empty but has a dimension of 65555555555");
  write_raw(d / "ok.npy", npy_with_shape("(1000, 0)"));  // an ordinary empty array still reads
  npy::MappedArray m(d / "ok.npy");
  CHECK(m.rows() == 1000);
}

TEST_CASE("npy hostile: a shape whose byte count wraps around is rejected, not mapped", "[unit][npy][hostile]") {
  // 2^50 x 2^50 x 2^14 elements = 2^114, 0 modulo 2^64: the old numel() overflowed (undefined) to
  // 0, the size check accepted the empty body, and rows() = 2^50 rows were handed out.
  test::TempDir d("ne-npy-hostile");
  write_raw(d / "wrap.npy", npy_with_shape("(1125899906842624, 1125899906842624, 16384)"));
  require_data_error(d / "wrap.npy", "absurdly large");
  write_raw(d / "wrap0.npy", npy_with_shape("(0, 1125899906842624, 1125899906842624)"));
  require_data_error(d / "wrap0.npy", "absurdly large");
  CHECK_THROWS_AS(npy::load<float>(d / "wrap.npy"), DataError);
  // one dimension past 2^50 is out of range on its own
  write_raw(d / "dim.npy", npy_with_shape("(4611686018427387904, 4)"));
  require_data_error(d / "dim.npy", "dimension out of range");
}

TEST_CASE("npy hostile: too many dimensions, truncated header and body, huge v2 header length", "[unit][npy][hostile]") {
  test::TempDir d("ne-npy-hostile");
  std::string many = "(";
  for (int k = 0; k < 65; ++k) many += "1, ";
  write_raw(d / "dims.npy", npy_with_shape(many + ")"));
  require_data_error(d / "dims.npy", "more than 64 dimensions");
  write_raw(d / "body.npy", npy_with_shape("(1000000, 3)", "<f4", 12));
  require_data_error(d / "body.npy", "truncated");
  const std::string v2 = std::string("\x93NUMPY\x02\x00\xff\xff\xff\xff", 12) + "{'descr': '<f4'";
  write_raw(d / "v2.npy", v2);
  require_data_error(d / "v2.npy", "truncated .npy header");
  write_raw(d / "head.npy", npy_with_shape("(3,)").substr(0, 30));
  require_data_error(d / "head.npy", "truncated .npy header");
}

TEST_CASE("npy hostile: a non-UTF-8 file name is named as it is", "[unit][npy][hostile]") {
  test::TempDir d("ne-npy-hostile");
  const auto p = d / std::string("bad-\xff\xfe-name.npy");
  write_raw(p, "not an npy file at all");
  require_data_error(p, "bad magic");
}
