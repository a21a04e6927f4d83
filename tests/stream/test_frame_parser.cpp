// The stream's frame parser (src/stream/frame_parser.h): the schema, padding persons, and every
// kind of bad line with a reason.
#include <catch2/catch.hpp>

#include "stream/frame_parser.h"

using namespace ne::stream;
using Status = ParsedLine::Status;

namespace {
const FrameShape kShape{2, 3, 2};  // 2 joints, xyz, 2 persons
std::string why(const std::string& line, const FrameShape& s = kShape) {
  const auto p = parse_frame(line, s);
  return p.status == Status::bad ? p.error : "(not bad)";
}
}  // namespace

TEST_CASE("stream frames: one person (joints) and several (persons), zero-padded to the model's persons",
          "[unit][stream]") {
  auto p = parse_frame(R"({"frame": 17, "joints": [[1, 2, 3], [4.5, -5, 6e-1]], "extra": "ignored"})", kShape);
  REQUIRE(p.status == Status::ok);
  REQUIRE(p.frame.number == 17);
  REQUIRE(p.frame.persons_given == 1);
  REQUIRE(p.frame.coords == std::vector<float>{1, 2, 3, 4.5f, -5, 0.6f, 0, 0, 0, 0, 0, 0});
  auto q = parse_frame(R"({"persons": [[[1,1,1],[2,2,2]], [[3,3,3],[4,4,4]], [[9,9,9],[9,9,9]]]})", kShape);
  REQUIRE(q.status == Status::ok);
  REQUIRE(q.frame.number == -1);      // no "frame": the session numbers it
  REQUIRE(q.frame.persons_given == 3);  // the third dropped (the model takes 2)
  REQUIRE(q.frame.coords == std::vector<float>{1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4});
  REQUIRE(parse_frame("  \t\r", kShape).status == Status::blank);
}

TEST_CASE("stream frames: bad lines are bad with the reason, never an exception", "[unit][stream]") {
  REQUIRE(why("not json") == "not JSON");
  REQUIRE(why("{\"joints\": [[1,2,3]") == "not JSON");
  REQUIRE(why("[1, 2, 3]") == "not a JSON object");
  REQUIRE(why("{\"frame\": 3}") == "no \"joints\" or \"persons\" key");
  REQUIRE(why(R"({"joints": [[1,2,3],[1,2,3]], "persons": []})") == "both \"joints\" and \"persons\"");
  REQUIRE(why(R"({"joints": [[1,2,3]]})") == "1 joints, the model takes 2");
  REQUIRE(why(R"({"joints": [[1,2,3],[1,2]]})") == "joint 1: expected 3 numbers");
  REQUIRE(why(R"({"joints": [[1,2,3],[1,"2",3]]})") == "joint 1: a coordinate is not a number");
  REQUIRE(why(R"({"joints": [[1,2,3],[1,2,1e39]]})") == "joint 1: a coordinate is not finite");  // beyond float
  REQUIRE(why(R"({"joints": [[NaN,2,3],[1,2,3]]})") == "not JSON");  // JSON has no NaN
  REQUIRE(why(R"({"persons": []})") == "\"persons\" is not a non-empty array");
  REQUIRE(why(R"({"persons": [[[1,2,3],[1,2,3]], 5]})") == "person 1: a person is not an array of joints");
  REQUIRE(why(R"({"frame": 1.5, "joints": [[1,2,3],[1,2,3]]})") == "\"frame\" is not an integer");
  REQUIRE(why(R"({"frame": -2, "joints": [[1,2,3],[1,2,3]]})") == "\"frame\" is negative or too large");
  REQUIRE(why(R"({"frame": 18446744073709551615, "joints": [[1,2,3],[1,2,3]]})") == "\"frame\" is negative or too large");
  REQUIRE(why(std::string(kMaxLineBytes + 1, ' ') + "x") == "line longer than 1048576 bytes");
  REQUIRE(why(std::string(200000, '[')) == "not JSON");  // deep nesting: no stack overflow
}
