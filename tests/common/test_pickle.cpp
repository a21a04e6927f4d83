// The bounded pickle reader (common/pickle.h) on pickles written by Python's pickle module
// (bytes below printed by `pickle.dumps(obj, protocol).hex()`), and its errors.
#include <catch2/catch.hpp>

#include <string>

#include "common/error.h"
#include "common/pickle.h"
#include "common/pickle_numpy.h"

using namespace ne;
using pickle::Value;

namespace {

std::string unhex(const std::string& h) {
  std::string out;
  for (std::size_t k = 0; k + 1 < h.size(); k += 2) out.push_back(static_cast<char>(std::stoi(h.substr(k, 2), nullptr, 16)));
  return out;
}

// {'a': [1, -2, 3.5, 'x', 300, -70000, 2**40], 'b': (True, None), 'c': b'\x00\xffz'}
void check_example(const Value& v) {
  REQUIRE(v.kind == Value::dict);
  const Value* a = v.get("a");
  REQUIRE(a);
  REQUIRE(a->kind == Value::list);
  REQUIRE(a->items.size() == 7);
  CHECK(a->items[0]->i == 1);
  CHECK(a->items[1]->i == -2);
  CHECK(a->items[2]->d == 3.5);
  CHECK(a->items[3]->s == "x");
  CHECK(a->items[4]->i == 300);
  CHECK(a->items[5]->i == -70000);
  CHECK(a->items[6]->i == (std::int64_t{1} << 40));
  const Value* b = v.get("b");
  REQUIRE((b && b->kind == Value::tuple && b->items.size() == 2));
  CHECK((b->items[0]->kind == Value::boolean && b->items[0]->i == 1));
  CHECK(b->items[1]->kind == Value::none);
  const Value* c = v.get("c");
  REQUIRE((c && c->kind == Value::bytes));
  CHECK(c->b == std::string("\x00\xffz", 3));
}

std::string error_of(const std::string& bytes) {
  try {
    pickle::Machine m(bytes, "f.pkl", pickle::fail_as<DataError>);
    m.run();
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("pickle reader: protocol 2 (bytes as _codecs.encode latin-1) and protocol 4 (frames, memoize)", "[unit][pickle]") {
  const std::string p2 = unhex(
      "80027d71002858010000006171015d7102284b014afeffffff47400c00000000000058010000007871034d2c014a90eefeff8a0600000000"
      "0001655801000000627104884e8671055801000000637106635f636f646563730a656e636f64650a7107580400000000c3bf7a710858060"
      "000006c6174696e31710986710a52710b752e");
  const std::string p4 = unhex(
      "80049543000000000000007d94288c0161945d94284b014afeffffff47400c0000000000008c0178944d2c014a90eefeff8a06000000000"
      "001658c016294884e86948c016394430300ff7a94752e");
  for (const auto* bytes : {&p2, &p4}) {
    pickle::Machine m(*bytes, "f.pkl", pickle::fail_as<DataError>);
    check_example(*m.run());
  }
}

TEST_CASE("pickle reader: memo references share one object", "[unit][pickle]") {
  const std::string bytes = unhex("80025d7100285d71015d7102284b014b0265616801652e");  // l = [[1, 2]]; [l, l]
  pickle::Machine m(bytes, "f.pkl", pickle::fail_as<DataError>);
  const Value* v = m.run();
  REQUIRE(v->items.size() == 2);
  REQUIRE(v->items[0] == v->items[1]);
  REQUIRE(v->items[0]->items[0]->items[1]->i == 2);
}

TEST_CASE("pickle reader errors name the file and what was wrong", "[unit][pickle]") {
  CHECK(error_of(unhex("80025d7100284b01")) == "f.pkl: truncated pickle");
  CHECK(error_of(unhex("8002680565")).find("f.pkl: pickle memo entry 5 used before it was set") == 0);
  CHECK(error_of(unhex("800261")) == "f.pkl: pickle stack underflow");
  CHECK(error_of(unhex("80024b01582e")).find("truncated pickle") != std::string::npos);  // BINUNICODE length past the end
  CHECK(error_of(unhex("8002ff")).find("unsupported pickle opcode 0xff at byte 2") != std::string::npos);
  CHECK(error_of(unhex("80024b014b014b0173")).find("SETITEM on something that is not a dict") != std::string::npos);
  CHECK(error_of(unhex("80028b090000002e")).find("wider than 64 bits") != std::string::npos);
  CHECK(error_of(unhex("800297")).find("out-of-band") != std::string::npos);
}

TEST_CASE("numpy scalars and arrays from their pickled form", "[unit][pickle]") {
  // np.int64(7) and np.arange(3, dtype=np.float32), printed by pickle.dumps(..., protocol=2).hex()
  const std::string i7 = unhex(
      "8002636e756d70792e636f72652e6d756c746961727261790a7363616c61720a7100636e756d70790a64747970650a710158020000006938"
      "71028988877103527104284b0358010000003c71054e4e4e4affffffff4affffffff4b0074710662635f636f646563730a656e636f6465"
      "0a710758080000000700000000000000710858060000006c6174696e31710986710a52710b86710c52710d2e");
  pickle::Machine m(i7, "s.pkl", pickle::fail_as<DataError>);
  std::int64_t i = 0;
  REQUIRE(pickle::as_int(*m.run(), i));
  REQUIRE(i == 7);
  const std::string arange = unhex(
      "8002636e756d70792e636f72652e6d756c746961727261790a5f7265636f6e7374727563740a7100636e756d70790a6e6461727261790a"
      "71014b00857102635f636f646563730a656e636f64650a7103580100000062710458060000006c6174696e317105867106527107877108"
      "527109284b014b0385710a636e756d70790a64747970650a710b58020000006634710c898887710d52710e284b0358010000003c710f4e4e"
      "4e4affffffff4affffffff4b0074711062896803580d000000000000000000c2803f0000004071116805867112527113747114622e");
  pickle::Machine ma(arange, "a.pkl", pickle::fail_as<DataError>);
  const Value* v = ma.run();
  REQUIRE(pickle::is_ndarray(*v));
  const auto a = pickle::as_ndarray(*v, "a.pkl", pickle::fail_as<DataError>);
  REQUIRE(a.shape == std::vector<std::int64_t>{3});
  REQUIRE(a.dtype_str() == "float32");
  REQUIRE(pickle::to_float32(a, "a.pkl", pickle::fail_as<DataError>) == std::vector<float>{0.f, 1.f, 2.f});
}
