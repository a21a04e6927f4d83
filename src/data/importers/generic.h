#pragma once
// `prepare generic`: any skeleton dataset, from a JSON manifest plus one CSV file per sequence
// (format in docs/importers.md):
//   manifest: name, class_names or num_classes, channels, persons, max_frames (0 = longest), units,
//             skeleton {name, num_joints, center, index_base, inward_edges (directed child -> parent)
//             or edges (undirected, oriented breadth-first from the centre), bone_pairs},
//             optional split_by {key: subject|view, <split>: [ids]...},
//             samples [{name, file, label, subject, view, split}]
//   sequence: one frame per line, persons x joints x channels numbers (person-major, then joint,
//             then channel), separated by commas and/or blanks; '#' lines and blank lines skipped.
// Writes the dataset folder plus {split}_samples.tsv (name, label, subject, view, frames). Within a
// split, samples are sorted by name (the manifest order does not matter); splits are ordered
// train, the others by name, test. {split}_frames.npy holds each sequence's true length (its
// number of frame lines), not the count of non-zero frames.
#include <filesystem>
#include <string>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct GenericOptions {
  std::filesystem::path manifest;
  std::filesystem::path out;
  bool skip_bad = false;
  bool strict = false;  // samples whose split_by id matches no split are an error (else counted and reported)
};

Report import_generic(const GenericOptions& opt);

// `prepare generic --dry-run`: reads and checks the manifest and every sequence file as the import
// does, writes nothing, and returns what would be imported (per split and per class counts, frames
// min/median/max, joints, the oriented edges, persons, samples in no split, skipped files, warnings).
std::string dry_run_generic(const GenericOptions& opt);

}  // namespace ne::data::import
