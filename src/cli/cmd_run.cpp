// noiseerasar run --config configs/demo.json [--out RUNS_DIR] [--fresh]: the whole pipeline.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "train/pipeline/pipeline.h"

namespace ne::cli {
namespace {

int run_run(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Run the NoiseEraSAR pipeline: noise -> ce baseline -> co-teaching x3 -> select -> "
                                 "CM-MoE -> ensemble -> summary");
  opts.add_options()("config", "pipeline config (configs/*.json)", cxxopts::value<std::string>())(
      "out", "runs directory (overrides the config's \"out\")", cxxopts::value<std::string>())(
      "fresh", "rerun every stage instead of skipping finished ones")(
      "seed", "run one seed S of the config: noise and training seed S, run name <name>-seedS",
      cxxopts::value<std::uint64_t>());
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("config"), ConfigError, "--config is required (e.g. configs/demo.json)");
  train::PipelineOptions po;
  po.config = r["config"].as<std::string>();
  if (r.count("out")) po.out_override = r["out"].as<std::string>();
  po.fresh = r.count("fresh") > 0;
  if (r.count("seed")) po.seed = r["seed"].as<std::uint64_t>();
  NE_CHECK(!r.count("seed") || po.seed > 0, ConfigError, "--seed must be >= 1");
  auto summary = train::run_pipeline(po);
  std::cout << train::format_summary_md(summary);
  return 0;
}

NE_COMMAND("run", "run the whole NoiseEraSAR pipeline from a config", run_run);

}  // namespace
}  // namespace ne::cli
