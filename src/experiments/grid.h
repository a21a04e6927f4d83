#pragma once
// Running a grid (grid_config.h): every cell is a child process `<exe> run --config
// OUT/grid/<cell>.json --threads T` in its own process group, its output in OUT/<cell>/grid.log.
//
// State lives in one small file per cell, OUT/<cell>/grid_cell.json (state, exit code, error,
// wall time), so job-array tasks running different cells never write the same file; the grid's
// status file OUT/grid_status.json is rebuilt from them after every change.
//   - a cell is done when its state is "done", its summary.json exists and its run config is
//     unchanged; done cells are skipped on rerun (a changed config reruns the cell, whose
//     finished stages the pipeline still skips);
//   - a failing cell is recorded ("failed", its exit code and last error line) and the others go on;
//   - SIGINT/SIGTERM: no new cell starts, each running cell gets one SIGINT (it checkpoints and
//     exits), those cells are recorded "interrupted", and a rerun resumes them.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiments/grid_config.h"

namespace ne::experiments {

struct GridRunOptions {
  std::filesystem::path out;         // the grid's folder
  std::filesystem::path executable;  // the noiseerasar binary the cells run
  int jobs = 0;                      // cells at once (0: default_jobs)
  int threads = 0;                   // intra-op threads in all (0: every core); each cell gets threads / jobs
  bool fresh = false;                // rerun done cells too
  std::vector<std::string> extra_args;  // appended to every cell's `run` command line (e.g. --quiet)
};

struct CellStatus {
  std::string state = "pending";  // pending | running | done | failed | interrupted
  double wall_s = 0;
  int exit_code = 0;
  std::string error;
};

// Writes OUT/grid/grid.json (the grid config as expanded) and OUT/grid/<cell>.json for every cell.
void write_cell_configs(const GridConfig& g, const std::filesystem::path& out);
CellStatus read_cell_status(const GridCell& c, const std::filesystem::path& out);
bool cell_done(const GridCell& c, const std::filesystem::path& out);
// The `--list` table: index, cell, state, wall time, error.
std::string format_cell_list(const GridConfig& g, const std::filesystem::path& out);
// Rebuilds OUT/grid_status.json from the cells' files; returns its content.
nlohmann::json write_grid_status(const GridConfig& g, const std::filesystem::path& out);

// --jobs 0: one 1-thread cell per core on CPU (on 2 cores, two 1-thread cells finished the smoke
// grid in 151 s against 234 s for one 2-thread cell at a time), one cell at a time when any cell
// trains on CUDA (cells would share the GPU).
int default_jobs(const GridConfig& g, int threads);

struct GridRunResult {
  int done = 0, failed = 0, skipped = 0, interrupted = 0;
};
// Runs the given cells (all when `only` is empty), `jobs` at once. Returns the counts; a failed cell
// does not stop the others.
GridRunResult run_grid(const GridConfig& g, const GridRunOptions& o, const std::vector<std::size_t>& only = {});

}  // namespace ne::experiments
