#pragma once
// OpenPose --write_json output -> one dataset folder: one folder per sample under --root holding
// <anything>_<12-digit frame number>_keypoints.json files ({"people": [{"pose_keypoints_2d":
// [x, y, c, ...]}, ...]}), and a labels CSV `sample,label[,split]`. BODY_25 (75 numbers per
// person, layout body25) or COCO-18 (54, layout openpose18), detected from the files; frame t of
// a sample = its frame number - the sample's first number (gaps are zero frames); then the
// Kinetics feeder's person rules (pose_frames.h). With --image-size W,H: x/W - 0.5, y/H - 0.5 (the
// ST-GCN demo's json_pack then the feeder's centring); without: raw pixels. docs/importers.md.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct OpenposeOptions {
  std::filesystem::path root;     // one folder per sample
  std::filesystem::path labels;   // CSV: sample,label[,split]
  std::filesystem::path classes;  // optional: one class name per line
  std::filesystem::path out;
  int image_w = 0, image_h = 0;  // 0: raw pixels (a warning)
  int max_frames = 300;          // T: a frame beyond it is an error
  int persons = 2;               // M (1..5)
  bool skip_bad = false;
};

struct OpenposeSample {
  std::string name, split;  // split: train | test
  int label = 0;
  int line = 0;  // in the CSV
};
struct OpenposeLabels {
  std::vector<OpenposeSample> samples;  // CSV order
  std::vector<std::string> class_names;
};
// The labels CSV (label: a class name or a 0-based index); with `classes` the class list is that
// file, without it the sorted distinct names, or class_0..class_<max> when every label is an index.
OpenposeLabels read_openpose_labels(const std::filesystem::path& csv, const std::filesystem::path& classes);

struct OpenposeFrameFile {
  std::filesystem::path path;
  std::int64_t number = 0;
};
// A sample folder's *_keypoints.json files sorted by frame number (other files are ignored);
// DataError naming the folder or file when it has none, a name lacks the 12-digit number, or two
// files share a number.
std::vector<OpenposeFrameFile> list_openpose_frames(const std::filesystem::path& dir);

struct OpenposeFrame {
  int numbers = 0;  // per person: 75 (BODY_25) or 54 (COCO-18); 0 when the frame has no people
  std::vector<std::vector<double>> people;
};
// One frame file; DataError naming the file (and person) when it is not such a file.
OpenposeFrame read_openpose_frame(const std::filesystem::path& file);

Report import_openpose(const OpenposeOptions& opt);

}  // namespace ne::data::import
