#pragma once
// ST-GCN's Kinetics-skeleton JSON (one <id>.json per clip, label index files) -> one dataset
// folder, following the official feeder (mmskeleton origin_stgcn_repo feeder/feeder_kinetics.py):
// (C = 3: x, y, score; T = --max-frames; V = 18 OpenPose COCO joints; M = --persons), frames
// filled at their frame_index, the first 5 persons of a frame kept, then pose_frames.h's rules.
// Split folders under --root: train/ or kinetics_train/ -> "train", val/ or kinetics_val/ -> "test".
// Rules, counts and errors: docs/importers.md.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "data/importers/import_common.h"
#include "data/importers/pose_frames.h"

namespace ne::data::import {

struct KineticsOptions {
  std::filesystem::path root;                 // holds the split folders
  std::vector<std::filesystem::path> labels;  // label index files (kinetics_{train,val}_label.json)
  std::filesystem::path out;
  int num_classes = 400;
  int max_frames = 300;  // T: a frame_index outside [0, T) is an error
  int persons = 2;       // M: the top persons per frame by summed score (1..5)
  bool skip_bad = false;
};

struct KineticsLabel {
  bool has_skeleton = true;
  std::string label;
  int label_index = 0;
};

// Class index -> name, with where each name came from; a second, different name for an index is
// a DataError naming both sources.
class ClassNames {
 public:
  void add(int index, const std::string& name, const std::string& source);
  std::vector<std::string> names(int num_classes) const;  // unnamed classes: "class_<i>"
  int named(int num_classes) const;                       // how many of 0..K-1 have a name

 private:
  std::map<int, std::pair<std::string, std::string>> by_index_;  // index -> (name, source)
};

// The label index files: id -> entry (an id in two files with different entries is an error) and
// the class names they give.
struct KineticsLabels {
  std::map<std::string, KineticsLabel> by_id;
  ClassNames names;
};
KineticsLabels read_kinetics_labels(const std::vector<std::filesystem::path>& files);

struct KineticsClip {
  std::string id;  // the file's stem
  int label_index = 0;
  std::string label;  // empty when the clip has no "label"
  int entries = 0;    // frame entries in "data"
};
// Parses one clip file into `buf` (cleared first): the first kPersonSlots persons of each frame at
// row frame_index (a repeated frame_index overwrites the slots it fills, as the feeder). DataError
// naming the file (and entry / frame / person) on any problem.
KineticsClip read_kinetics_clip(const std::filesystem::path& file, PoseBuffer& buf);

Report import_kinetics_skeleton(const KineticsOptions& opt);

}  // namespace ne::data::import
