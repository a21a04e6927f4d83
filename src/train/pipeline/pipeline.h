#pragma once
// `noiseerasar run`: the whole NoiseEraSAR benchmark pipeline from one JSON config:
//   dataset (synthetic if missing) -> noise -> a graph of stages (stage_graph.h, stage_nodes.h):
//   ce baseline (joint), SOP / NPC, co-teaching per modality -> ensemble, global selection ->
//   CM-MoE -> summary.md / summary.json, written from the nodes' results.
// Stage-level resume: a finished stage (its outputs present, same config, no input newer) is
// skipped on rerun; an interrupted training stage continues from its checkpoint.
#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "common/config_root.h"
#include "train/config.h"
#include "train/pipeline/stage_graph.h"

namespace ne::train {

struct PipelineOptions {
  std::filesystem::path config;    // configs/*.json
  std::string out_override;        // --out
  bool fresh = false;              // --fresh: rerun every stage
  std::uint64_t seed = 0;          // --seed S (> 0): noise and training seed S, run name "<name>-seedS"
  int jobs = 1;                    // --jobs J: the ready training stages J at a time (StageGraph::run_in_children)
  int threads = 1;                 // the threads to split between them
  std::string only_stage;          // --only-stage NAME: prepare, run that stage, stop (what --jobs children run)
  std::optional<ParallelNets> parallel_nets;  // --parallel-nets: every stage's parallel_nets
  std::filesystem::path branch_from;  // --branch-from RUN_DIR: that run's finished stages copied first (branch_run.h)
};

class Pipeline {
 public:
  // Reads and checks the config and resolves the run directory; nothing is written yet.
  explicit Pipeline(PipelineOptions po);
  // `run --list-stages`: every stage with its inputs and state (done / stale: why / to run: why).
  std::string list_stages();
  // Prepares the dataset and the noisy labels, runs the graph and writes the summary; returns
  // summary.json's content ({"only_stage": NAME, "result": ...} with only_stage).
  nlohmann::json run();

 private:
  // the dataset (generated when missing if `write`; else left absent, ctx_.ds null), the noise, the context
  void prepare(bool write);
  void set_base();  // ctx_.base: the stages' base config
  Job child_job(const std::string& stage, int threads) const;
  // summary.json from the nodes' results, their rows in graph order
  nlohmann::json summary(const std::vector<std::string>& order, const StageResults& results) const;
  PipelineOptions po_;
  ConfigRoot root_;  // what the config's relative paths resolved against (named in errors)
  std::string name_;
  RunContext ctx_;
};

// Formats summary.json as the Markdown table written to summary.md.
std::string format_summary_md(const nlohmann::json& summary);

}  // namespace ne::train
