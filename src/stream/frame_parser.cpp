#include "stream/frame_parser.h"

#include <cfloat>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace ne::stream {
namespace {

using json = nlohmann::json;

// One person: V joints of C finite numbers, written into out (V * C floats). Empty string: fine.
std::string read_person(const json& p, const FrameShape& s, float* out) {
  if (!p.is_array()) return "a person is not an array of joints";
  if (static_cast<int>(p.size()) != s.joints) return fmt::format("{} joints, the model takes {}", p.size(), s.joints);
  for (int v = 0; v < s.joints; ++v) {
    const auto& j = p[v];
    if (!j.is_array() || static_cast<int>(j.size()) != s.channels)
      return fmt::format("joint {}: expected {} numbers", v, s.channels);
    for (int c = 0; c < s.channels; ++c) {
      if (!j[c].is_number()) return fmt::format("joint {}: a coordinate is not a number", v);
      const double d = j[c].get<double>();
      // a double beyond float's range would be undefined to convert
      if (!std::isfinite(d) || std::fabs(d) > FLT_MAX) return fmt::format("joint {}: a coordinate is not finite", v);
      out[v * s.channels + c] = static_cast<float>(d);
    }
  }
  return {};
}

// The persons of the object: [person] for "joints", the list for "persons".
std::string read_persons(const json& o, const FrameShape& s, Frame& f) {
  const bool one = o.contains("joints"), many = o.contains("persons");
  if (one == many) return one ? "both \"joints\" and \"persons\"" : "no \"joints\" or \"persons\" key";
  const json& list = many ? o["persons"] : o["joints"];
  if (many && (!list.is_array() || list.empty())) return "\"persons\" is not a non-empty array";
  const std::size_t per = static_cast<std::size_t>(s.joints) * s.channels;
  f.coords.assign(s.floats(), 0.f);
  std::vector<float> scratch(per);
  const std::size_t n = many ? list.size() : 1;
  for (std::size_t p = 0; p < n; ++p) {
    float* dst = p < static_cast<std::size_t>(s.persons) ? f.coords.data() + p * per : scratch.data();
    auto e = read_person(many ? list[p] : list, s, dst);
    if (!e.empty()) return many ? fmt::format("person {}: {}", p, e) : e;
  }
  f.persons_given = static_cast<int>(n);
  return {};
}

}  // namespace

ParsedLine parse_frame(std::string_view line, const FrameShape& shape) {
  ParsedLine r;
  if (line.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    r.status = ParsedLine::Status::blank;
    return r;
  }
  if (line.size() > kMaxLineBytes) {
    r.error = fmt::format("line longer than {} bytes", kMaxLineBytes);
    return r;
  }
  const json o = json::parse(line.begin(), line.end(), nullptr, /*allow_exceptions=*/false);
  if (o.is_discarded()) {
    r.error = "not JSON";
    return r;
  }
  if (!o.is_object()) {
    r.error = "not a JSON object";
    return r;
  }
  if (o.contains("frame")) {
    const auto& n = o["frame"];
    if (!n.is_number_integer()) {
      r.error = "\"frame\" is not an integer";
      return r;
    }
    r.frame.number = n.is_number_unsigned() && n.get<std::uint64_t>() > INT64_MAX ? -1 : n.get<std::int64_t>();
    if (r.frame.number < 0) {
      r.error = "\"frame\" is negative or too large";
      return r;
    }
  }
  r.error = read_persons(o, shape, r.frame);
  if (r.error.empty()) r.status = ParsedLine::Status::ok;
  return r;
}

}  // namespace ne::stream
