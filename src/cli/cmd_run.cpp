// noiseerasar run --config configs/demo.json [--out RUNS_DIR] [--fresh]: the whole pipeline.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/dist_flags.h"
#include "common/config_extends.h"
#include "common/json_util.h"
#include "dist/world.h"
#include "common/error.h"
#include "common/threads.h"
#include "train/pipeline/pipeline.h"

namespace ne::cli {
namespace {

int run_run(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Run the NoiseEraSAR pipeline: noise -> ce baseline -> co-teaching x3 -> select -> "
                                 "CM-MoE -> ensemble -> summary (a graph of stages: --list-stages)");
  opts.add_options()("config", "pipeline config (configs/*.json)", cxxopts::value<std::string>())(
      "out", "runs directory (overrides the config's \"out\")", cxxopts::value<std::string>())(
      "fresh", "rerun every stage instead of skipping finished ones")(
      "seed", "run one seed S of the config: noise and training seed S, run name <name>-seedS",
      cxxopts::value<std::uint64_t>())(
      "jobs", "the ready training stages (ce, SOP, NPC, each modality's co-teaching) J at a time as child "
      "processes, the --threads split between them (1: one after another)", cxxopts::value<int>()->default_value("1"))(
      "only-stage", "run the dataset and noise steps and this one stage (its training inputs must be done), then stop "
      "(what --jobs runs)", cxxopts::value<std::string>())(
      "list-stages", "print the config's stages with their inputs and state (done / stale: why / to run: why); "
      "runs nothing")(
      "branch-from", "first copy the finished stages of another run (RUN_DIR) that this one lacks, then run as "
      "usual: a copied stage whose configuration or inputs differ here reruns (a variant of a run without "
      "redoing what it shares)", cxxopts::value<std::string>())(
      "dump-config", "print the config as run reads it (its \"extends\" chain applied: docs/configs.md) and exit")(
      "parallel-nets", "co-teaching pairs and the CM-MoE: their networks side by side on two threads, the same "
      "numbers: auto (when 2 x threads fits the cores; off in --jobs children) | on | off", cxxopts::value<std::string>());
  add_dist_flags(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("config"), ConfigError, "--config is required (e.g. configs/demo.json)");
  train::PipelineOptions po;
  po.config = r["config"].as<std::string>();
  if (r.count("dump-config")) {
    std::cout << read_config(po.config).dump(2) << "\n";
    return 0;
  }
  if (r.count("out")) po.out_override = r["out"].as<std::string>();
  po.fresh = r.count("fresh") > 0;
  if (r.count("seed")) po.seed = r["seed"].as<std::uint64_t>();
  NE_CHECK(!r.count("seed") || po.seed > 0, ConfigError, "--seed must be >= 1");
  po.jobs = r["jobs"].as<int>();
  NE_CHECK(po.jobs >= 1, ConfigError, "--jobs must be >= 1, got {}", po.jobs);
  po.threads = resolve_threads(r["threads"].as<int>());
  if (r.count("parallel-nets")) po.parallel_nets = train::parse_parallel_nets(r["parallel-nets"].as<std::string>());
  if (r.count("only-stage")) po.only_stage = r["only-stage"].as<std::string>();
  if (r.count("branch-from")) po.branch_from = r["branch-from"].as<std::string>();
  NE_CHECK(!(r.count("branch-from") && r.count("list-stages")), ConfigError,
           "--branch-from copies stages and --list-stages runs nothing: branch first, then list");
  {  // the device of the config's train section picks the default backend
    const auto j = read_config(po.config);
    std::string device = "cpu";
    if (j.contains("train") && j["train"].is_object() && j["train"].contains("device") && j["train"]["device"].is_string())
      device = j["train"]["device"].get<std::string>();
    init_distributed(r, device);
  }
  NE_CHECK(po.jobs == 1 || !dist::active(), ConfigError, "--jobs runs stages as child processes; not inside a "
           "multi-process job");
  train::Pipeline pipeline(po);
  if (r.count("list-stages")) {
    std::cout << pipeline.list_stages();
    return 0;
  }
  auto summary = pipeline.run();
  if (dist::is_writer() && po.only_stage.empty()) std::cout << train::format_summary_md(summary);
  return 0;
}

NE_COMMAND("run", "run the whole NoiseEraSAR pipeline from a config", run_run);

}  // namespace
}  // namespace ne::cli
