// noiseerasar grid --config configs/grid-*.json [--out DIR] [--list] [--cell N] [--jobs J] [--fresh]:
// a benchmark grid, one `run` child process per cell (experiments/grid.h).
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "common/child_process.h"
#include "common/error.h"
#include "common/log.h"
#include "experiments/grid.h"
#include "train/config.h"
#include "train/pipeline/pipeline_config.h"

namespace ne::cli {
namespace {

// Every cell's run config is checked before anything runs: a typo fails the grid, not cell 37.
void validate(const experiments::GridConfig& g, const std::string& what) {
  for (const auto& c : g.cells) {
    const std::string cw = fmt::format("{} (cell {} {})", what, c.index, c.name);
    auto pc = train::PipelineConfig::from_json(c.config, cw);
    train::TrainConfig t;
    t.merge_json(pc.train, cw + ": train");
  }
}

int run_grid_cmd(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Run a benchmark grid (datasets x backbones x noise x seeds x methods), one run per "
                                 "cell, resumable; then `noiseerasar report DIR`");
  opts.add_options()("config", "grid config (configs/grid-*.json)", cxxopts::value<std::string>())(
      "out", "grid folder (default: runs/<grid name>)", cxxopts::value<std::string>())(
      "list", "print every cell with its state and wall time, run nothing")(
      "count", "print the number of cells, run nothing (for --array=0-$((N-1)))")(
      "cell", "run only cell N (0-based, as --list numbers them; for job arrays)", cxxopts::value<std::size_t>())(
      "jobs", "cells at once, the --threads split between them (0: one 1-thread cell per core on CPU, one at a "
              "time on CUDA)",
      cxxopts::value<int>()->default_value("0"))(
      "fresh", "rerun finished cells too");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("config"), ConfigError, "--config is required (e.g. configs/grid-smoke.json)");
  const std::string file = r["config"].as<std::string>();
  // the grid name decides the default folder: read it once without an out folder, then expand for real
  const auto name = experiments::GridConfig::load(file, "runs").name;
  const std::filesystem::path out = r.count("out") ? std::filesystem::path(r["out"].as<std::string>())
                                                   : std::filesystem::path("runs") / name;
  const auto g = experiments::GridConfig::load(file, out);
  validate(g, file);
  if (r.count("count")) {
    std::cout << g.cells.size() << "\n";
    return 0;
  }
  if (r.count("list")) {
    experiments::write_cell_configs(g, out);
    std::cout << experiments::format_cell_list(g, out);
    experiments::write_grid_status(g, out);
    return 0;
  }
  experiments::GridRunOptions o;
  o.out = out;
  o.executable = self_executable();
  o.jobs = r["jobs"].as<int>();
  NE_CHECK(o.jobs >= 0, ConfigError, "--jobs must be >= 0, got {}", o.jobs);
  o.threads = r["threads"].as<int>();
  o.fresh = r.count("fresh") > 0;
  if (r.count("quiet")) o.extra_args.push_back("--quiet");
  std::vector<std::size_t> only;
  if (r.count("cell")) {
    const auto n = r["cell"].as<std::size_t>();
    NE_CHECK(n < g.cells.size(), ConfigError, "--cell {} is out of range: the grid has cells 0..{}", n, g.cells.size() - 1);
    only.push_back(n);
  }
  const auto res = experiments::run_grid(g, o, only);
  std::cout << fmt::format("grid {}: {} done, {} skipped (done before), {} failed, {} interrupted; status {}\n", g.name,
                           res.done, res.skipped, res.failed, res.interrupted, (out / "grid_status.json").string());
  if (res.interrupted > 0) return 130;
  return res.failed > 0 ? 1 : 0;
}

NE_COMMAND("grid", "run a benchmark grid of runs (resumable; --list, --cell N, --jobs J)", run_grid_cmd);

}  // namespace
}  // namespace ne::cli
