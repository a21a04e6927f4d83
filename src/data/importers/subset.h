#pragma once
// `prepare subset`: a dataset folder whose training split is a subset of another dataset's
// (a seeded draw of N samples per class, or the sample names listed in a file), the other splits
// copied unchanged. For experiments on small labelled sets (issue 29's 28-per-class proxy): the
// chosen names are the folder's train_names.txt, so a committed names file reproduces the subset
// exactly (--names) on any machine that holds the parent dataset.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct SubsetOptions {
  std::filesystem::path from;        // the parent dataset folder
  std::filesystem::path out;         // the folder to write
  std::string split = "train";       // the split to subsample (the others are copied)
  int per_class = 0;                 // N per class (seeded draw), or
  std::filesystem::path names;       // one sample name per line (blank lines and '#' comments skipped)
  std::uint64_t seed = 1;
};

// The rows of `labels` (split order) chosen by a seeded draw of `per_class` per class; DataError
// naming the class when one has fewer.
std::vector<std::int64_t> draw_per_class(const std::vector<std::int64_t>& labels, int num_classes, int per_class,
                                         std::uint64_t seed, const std::vector<std::string>& class_names = {});
// The rows of `split_names` listed in the names file, in split order; DataError naming the file and
// line for a name not in the split or listed twice.
std::vector<std::int64_t> rows_from_names_file(const std::filesystem::path& file,
                                               const std::vector<std::string>& split_names);

Report make_subset(const SubsetOptions& opt);

}  // namespace ne::data::import
