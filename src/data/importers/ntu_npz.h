#pragma once
// `prepare ntu-npz`: a CTR-GCN preprocessed NTU npz (NTU60_CS.npz, NTU60_CV.npz, NTU120_CSub.npz,
// NTU120_CSet.npz) -> one dataset folder.
//   x_train float32 (N, T, 150), column = person*75 + joint*3 + xyz; y_train one-hot (N, K)
//   float64 (or float32); x_test / y_test likewise.
// Rows are streamed from the archive (stored or deflated) one sample at a time.
#include <filesystem>
#include <string>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct NpzOptions {
  std::filesystem::path npz;
  std::filesystem::path out;   // the dataset folder
  std::string benchmark;       // empty: from the file name (_CS/_CSub -> xsub, _CV -> xview, _CSet -> xset)
};

std::string benchmark_from_npz_name(const std::string& stem);  // "" when the name says nothing
Report import_ntu_npz(const NpzOptions& opt);

}  // namespace ne::data::import
