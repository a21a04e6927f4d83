#pragma once
// NW-UCLA (CTR-GCN's all_sqe JSON files) -> one cross-view dataset folder.
//   each file aAA_sSS_eEE_vVV.json: {"file_name", "skeletons": [T][20][3], "label": 1..10}
//   train = views 1 and 2 (1,020 sequences), test = view 3 (464); samples sorted by name.
// Values are stored raw (camera coordinates, metres, as float32), one person, zero-padded at
// the end to the longest sequence; the CTR-GCN UCLA feeder transform (docs/ucla-feeder.md)
// is applied at training time, not here.
#include <filesystem>
#include <string>
#include <vector>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct UclaOptions {
  std::filesystem::path raw;   // folder with the *.json files
  std::filesystem::path out;   // dataset folder to write
  std::vector<int> train_views = {1, 2};
  std::vector<int> test_views = {3};
  bool skip_bad = false;
};

struct UclaName {
  int action = 0, subject = 0, episode = 0, view = 0;
};
// Parses "a01_s01_e00_v01"; false when the stem does not have that form.
bool parse_ucla_name(const std::string& stem, UclaName& out);
// The 1-based class index (1..10) of an NW-UCLA action code (a01..a12 without a07, a10); 0 if unknown.
int ucla_class_of_action(int action);
const std::vector<std::string>& ucla_class_names();

// One parsed sequence file (raw values, as stored).
struct UclaSequence {
  std::string name;
  UclaName id;
  int label = 0;  // 0-based
  int frames = 0;
  std::vector<float> tvc;  // frames x 20 x 3
};
// Reads and checks one aAA_sSS_eEE_vVV.json file; DataError naming the file on any problem.
UclaSequence read_ucla_sequence(const std::filesystem::path& file);

Report import_nw_ucla(const UclaOptions& opt);

}  // namespace ne::data::import
