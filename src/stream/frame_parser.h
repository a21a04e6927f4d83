#pragma once
// One frame of `noiseerasar stream`'s input: a JSON object on one line (docs/stream.md),
//   {"frame": 17, "joints": [[x, y, z], ...]}            one person, V joints of C numbers
//   {"frame": 17, "persons": [[[x, y, z], ...], ...]}    several persons
// "frame" (an integer) is optional; other keys are ignored. Torch-free (fuzzed:
// tests/fuzz/fuzz_stream_frame.cpp): any input gives ok, blank or bad with a reason, never throws.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ne::stream {

// What the model takes: V joints of C channels, M persons (fewer given: zero-padded, as the
// datasets store absent persons; more: the first M kept).
struct FrameShape {
  int joints = 25;
  int channels = 3;
  int persons = 1;
  std::size_t floats() const { return static_cast<std::size_t>(joints) * channels * persons; }
};

struct Frame {
  std::int64_t number = -1;   // the "frame" key; -1 when absent
  int persons_given = 0;      // persons in the line (before padding / truncation to shape.persons)
  std::vector<float> coords;  // (M, V, C) row-major, exactly shape.floats()
};

struct ParsedLine {
  enum class Status { ok, blank, bad };
  Status status = Status::bad;
  Frame frame;                // status ok
  std::string error;          // status bad: why, one line
};

constexpr std::size_t kMaxLineBytes = std::size_t(1) << 20;  // longer lines are bad (not parsed)

// A blank (whitespace-only) line is `blank`; anything else not a valid frame of `shape` is `bad`.
ParsedLine parse_frame(std::string_view line, const FrameShape& shape);

}  // namespace ne::stream
