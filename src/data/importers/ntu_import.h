#pragma once
// `prepare ntu`: raw NTU RGB+D 60/120 .skeleton files -> one dataset folder per benchmark
// (DIR/xsub, DIR/xview or DIR/xset), following the official CTR-GCN preprocessing exactly.
// Memory: one sequence at a time; samples stream into the output files. Each benchmark is written
// to a temporary sibling folder, renamed into place once all have been written (none on error).
#include <filesystem>
#include <string>
#include <vector>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct NtuOptions {
  std::filesystem::path raw;     // folder with <name>.skeleton
  std::filesystem::path stats;   // statistics folder
  std::filesystem::path out;     // parent of the benchmark folders
  std::vector<std::string> benchmarks;  // empty: all of the detected dataset
  bool skip_bad = false;
  int max_frames = 300;
  std::string pad = "auto";      // second actor of one-actor sequences: auto | zeros | copy
};

Report import_ntu(const NtuOptions& opt);

}  // namespace ne::data::import
