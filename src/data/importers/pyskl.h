#pragma once
// pyskl / mmaction2 skeleton annotations (one pickle per dataset) -> one dataset folder.
//   {"split": {name: [frame_dir, ...]}, "annotations": [{"frame_dir", "label", "total_frames",
//    "img_shape", "keypoint" (M, T, V, C) float, "keypoint_score" (M, T, V) (2D only), ...}]}
//   (or a bare list of annotations, then every sample is in "train"). Read natively by the bounded
// pickle reader (common/pickle.h, protocols 2-5) over a memory-mapped file: the arrays are never
// copied whole, samples stream into the dataset one at a time.
#include <filesystem>
#include <string>
#include <vector>

#include "data/importers/import_common.h"

namespace ne::data::import {

struct PysklOptions {
  std::filesystem::path ann;   // the annotation pickle
  std::filesystem::path out;   // dataset folder to write
  // pyskl split names: the first becomes our "train", the second our "test" (e.g. xsub_train,xsub_val);
  // empty: one "train" split of every annotation (a file without "split" allows nothing else)
  std::vector<std::string> splits;
  int persons = 2;             // M kept: the top M by mean keypoint_score (file order without scores)
  int max_frames = 0;          // T stored; 0: the longest selected sample (longer ones are cut, counted)
  std::filesystem::path layout;   // JSON with a generic-manifest "skeleton" for joint counts not known
  std::filesystem::path classes;  // class names, one per line (else "class 0", ...)
  int num_classes = 0;         // 0: the --classes count, else the largest label + 1
  bool score = true;           // keypoint_score as the last channel (pyskl's 2D configs do)
  bool normalize_2d = true;    // 2D: pyskl's PreNormalize2D, ((x - w/2) / (w/2), (y - h/2) / (h/2)) by img_shape
  bool skip_bad = false;
};

Report import_pyskl(const PysklOptions& opt);

}  // namespace ne::data::import
