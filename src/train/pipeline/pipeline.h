#pragma once
// `noiseerasar run`: the whole NoiseEraSAR benchmark pipeline from one JSON config:
//   dataset (synthetic if missing) -> noise -> ce baseline (joint) -> co-teaching per modality
//   -> global selection -> CM-MoE -> ensemble -> summary.md / summary.json.
// Stage-level resume: a finished stage (its outputs present, same config) is skipped on rerun;
// an interrupted training stage continues from its checkpoint.
#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "train/config.h"

namespace ne::train {

struct PipelineOptions {
  std::filesystem::path config;    // configs/*.json
  std::string out_override;        // --out
  bool fresh = false;              // --fresh: rerun every stage
  std::uint64_t seed = 0;          // --seed S (> 0): noise and training seed S, run name "<name>-seedS"
  int jobs = 1;                    // --jobs J: the independent training stages J at a time (parallel_stages.h)
  int threads = 1;                 // the threads to split between them
  std::string only_stage;          // --only-stage NAME: prepare, run that training stage, stop (a --jobs child)
  std::optional<ParallelNets> parallel_nets;  // --parallel-nets: every stage's parallel_nets
};

// Returns summary.json's content ({"only_stage": NAME, "result": ...} with only_stage).
nlohmann::json run_pipeline(const PipelineOptions& po);
// Formats summary.json as the Markdown table written to summary.md.
std::string format_summary_md(const nlohmann::json& summary);

}  // namespace ne::train
