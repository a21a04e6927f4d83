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
