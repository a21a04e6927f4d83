#pragma once
// `noiseerasar grid` configs (configs/grid-*.json): a benchmark grid = datasets x backbones x
// noise settings x seeds x methods over one base run config. Each cell is one `noiseerasar run`
// of one method group in its own run directory, named from its coordinates.
//
//   {
//     "name": "grid-smoke",
//     "root": "..",                          // relative paths resolve against this (from the file's folder)
//     "base": "configs/demo.json",           // a run config (path from the root; no "root": the working directory)
//     "run": { ... },                        // JSON merge patch applied to the base (optional)
//     "datasets": [{"name": "synth", "dataset": "data/synth", "synth": {...}}],  // name + run-config patch
//     "backbones": ["ctrgcn"],
//     "methods": ["ce", "sop", "npc", "coteach", "ensemble", "noiseerasar"],
//     "noise": [{"type": "symmetric", "ratio": 0.2}, {"type": "symmetric", "ratio": 0.8}],
//     "seeds": [1, 2, 3]
//   }
//
// "coteach" and "ensemble" are parts of the noiseerasar cell (its co-teaching experts and their
// fixed-weight ensemble); ratio 0 (or type "clean") trains on the clean labels. Torch-free.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::experiments {

inline constexpr std::size_t kMaxCells = 10000;  // a grid larger than this is refused (expanding it alone took seconds)

struct GridCell {
  std::size_t index = 0;  // 0-based, the order of `--list` and of `--cell N`
  std::string name;       // <dataset>-<backbone>-<noise>-<method>-seed<S>
  std::string dataset, backbone, noise_type, method;  // method: ce | sop | npc | noiseerasar
  double ratio = 0;
  std::uint64_t seed = 1;
  nlohmann::json config;  // the cell's complete run config
  nlohmann::json coords() const;
};

struct GridConfig {
  std::string name = "grid";
  std::string description;
  std::vector<std::string> methods;  // as given (report rows); cells use the groups
  std::vector<GridCell> cells;

  // Parses a grid config file (every error names it) and expands its cells; `out` is the grid's
  // output folder (each cell runs in out/<cell name>). Relative paths inside it (its "base", the
  // paths of "run" and "datasets", the base's own) resolve against its root (common/config_root.h):
  // the cells' configs hold them resolved, and no "root" key.
  static GridConfig load(const std::filesystem::path& file, const std::filesystem::path& out);
  // `file`: the file j was read from (its "root" is relative to that file's folder); empty: none.
  static GridConfig from_json(nlohmann::json j, const std::string& what, const std::filesystem::path& out,
                              const std::filesystem::path& file = {});
};

// The method group a grid method belongs to (common/vocabulary.h: coteach, ensemble ->
// noiseerasar); ConfigError when it is not a grid method.
std::string method_group(const std::string& method);

}  // namespace ne::experiments
