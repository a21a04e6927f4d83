#pragma once
// `prepare generic`: any skeleton dataset, from a JSON manifest plus one CSV file per sequence
// (format in docs/importers.md):
//   manifest: name, class_names or num_classes, channels, persons, max_frames (0 = longest), units,
//             skeleton {name, num_joints, center, index_base, inward_edges}, optional split_by
//             {key: subject|view, <split>: [ids]...}, samples [{name, file, label, subject, view, split}]
//   sequence: one frame per line, persons x joints x channels numbers (person-major, then joint,
//             then channel), separated by commas and/or blanks; '#' lines and blank lines skipped.
// Writes the dataset folder plus {split}_samples.tsv (name, label, subject, view, frames).
#include <filesystem>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct GenericOptions {
  std::filesystem::path manifest;
  std::filesystem::path out;
  bool skip_bad = false;
};

Report import_generic(const GenericOptions& opt);

}  // namespace ne::data::import
