#pragma once
// Reading finished runs for `noiseerasar report`: every folder under RUNS_DIR (up to three levels
// down) holding a summary.json is one run; its rows become records with the run's coordinates.
// Coordinates come from summary.json's "coords" (written since the grid existed) or, for older
// runs, from the summary's dataset/noise and the stages' config.json/result.json (seed, backbone).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::experiments {

struct Record {
  std::string run;   // run folder, relative to RUNS_DIR
  std::string dataset, backbone, noise_type;
  double ratio = 0;
  std::uint64_t seed = 0;
  std::string method;    // ce, sop, npc, coteach-joint, coteach-bone, coteach-motion, ensemble, ensemble-val, noiseerasar
  std::string selected;  // the row's model-selection rule (best-val, last, ...)
  double top1 = 0, top5 = 0;
};

struct RunInfo {
  std::filesystem::path dir;  // absolute or as found
  std::string rel;            // relative to RUNS_DIR
  nlohmann::json summary;
  std::string dataset, backbone, noise_type;
  double ratio = 0;
  std::uint64_t seed = 0;
  std::vector<std::string> methods;  // the method groups the run was asked for (empty: all it has)
  std::vector<Record> records;
};

// Every run under `runs_dir`, sorted by folder name; DataError naming the file on a malformed summary.
std::vector<RunInfo> collect_runs(const std::filesystem::path& runs_dir);

}  // namespace ne::experiments
