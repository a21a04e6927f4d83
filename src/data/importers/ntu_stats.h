#pragma once
// The official NTU statistics files (algorithms.md §0.1) and the benchmark splits.
//   skes_available_name.txt  one sample name per line (SsssCcccPpppRrrrAaaa)
//   label/performer/camera/setup/replication.txt  aligned 1-based integers
// NTU-120 is detected from the names (a setup above 17 or an action above 60).
#include <filesystem>
#include <string>
#include <vector>

namespace ne::data::import {

struct NtuName {
  int setup = 0, camera = 0, performer = 0, replication = 0, action = 0;
};
bool parse_ntu_name(const std::string& name, NtuName& out);  // false if not SsssCcccPpppRrrrAaaa

struct NtuEntry {
  std::string name;
  NtuName id;   // from the statistics files
  int label = 0;  // 0-based
};

struct NtuStats {
  std::vector<NtuEntry> entries;   // in skes_available_name.txt order, minus the missing lists
  bool ntu120 = false;
  int num_classes() const { return ntu120 ? 120 : 60; }
  std::vector<std::string> excluded;  // names dropped because a missing-skeleton list names them
};

// Reads the statistics folder; checks alignment, integer ranges and that every name agrees with
// its label/performer/camera/setup/replication entries (DataError naming file and line).
NtuStats load_ntu_stats(const std::filesystem::path& dir);

// Benchmarks of a dataset: NTU-60 {xsub, xview}, NTU-120 {xsub, xset}.
std::vector<std::string> ntu_benchmarks(bool ntu120);

// The official split order: indices into `entries`, grouped by training subject / camera / setup
// in the reference ID order, each group in file order (seq_transformation get_indices).
struct NtuSplit {
  std::vector<int> train, test;
};
NtuSplit ntu_split(const std::vector<NtuEntry>& entries, const std::string& benchmark, bool ntu120);

// Training subject IDs of the cross-subject benchmark.
const std::vector<int>& ntu_xsub_train_subjects(bool ntu120);

}  // namespace ne::data::import
