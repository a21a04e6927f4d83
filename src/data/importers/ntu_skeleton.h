#pragma once
// Parser for raw NTU RGB+D .skeleton text files (CRLF or LF), following the official
// get_raw_skes_data step (algorithms.md §0.2): frames with 0 bodies are dropped, each bodyID
// accumulates its joints (x, y, z) and a contiguous "interval" of valid-frame indices, and with
// more than one bodyID each body gets its motion (sum over x, y, z of the variance of its joints).
// Every malformed input is a DataError "<file>:<line>: ...".
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace ne::data::import {

constexpr int kNtuJoints = 25;

struct NtuBody {
  std::string id;             // bodyID token, as text
  std::vector<float> joints;  // frames x 25 x 3, in order of appearance
  int start = 0;              // interval = [start, start + frames()) in valid-frame indices
  double motion = 0;          // only set when the sequence has > 1 bodyID
  int frames() const { return static_cast<int>(joints.size() / (kNtuJoints * 3)); }
  int end() const { return start + frames() - 1; }
};

struct NtuSequence {
  std::string name;
  int file_frames = 0;         // frame count on line 1
  int valid_frames = 0;        // frames with at least one body
  std::vector<int> dropped;    // 0-based indices of frames with no body
  std::vector<NtuBody> bodies; // in order of first appearance
};

// Motion of a body: sum over x, y, z of the variance of its joint coordinates, over all its
// frames or over the listed frame positions (0-based within the body). Computed in double.
double ntu_motion(const NtuBody& b, const std::vector<int>* frames = nullptr);

// Limits that make absurd counts an error before any allocation.
struct NtuLimits {
  int max_frames = 100000;
  int max_bodies = 32;
};

// Parses text already in memory; `what` names the file in errors.
NtuSequence parse_ntu_skeleton(std::string_view text, const std::string& name, const std::string& what,
                               const NtuLimits& lim = {});
// Reads and parses <path>; the sample name is the file stem.
NtuSequence read_ntu_skeleton(const std::filesystem::path& path, const NtuLimits& lim = {});

}  // namespace ne::data::import
