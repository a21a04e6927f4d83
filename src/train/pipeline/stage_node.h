#pragma once
// A stage of `noiseerasar run` as a node of a graph (stage_graph.h): it has a name, the names of
// the nodes whose outputs it reads (its inputs), a status computed from its directory alone (done /
// resumable / to start, and why: stage_runner.h's rules) and run(context) -> StageResult. The
// nodes of today's pipeline (stage_nodes.h): ce-joint, sop-joint, npc-joint, coteach-<modality>,
// ensemble, select, moe.
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/dataset.h"
#include "train/config.h"
#include "train/pipeline/pipeline_config.h"
#include "train/engine/process_context.h"
#include "train/pipeline/stage_runner.h"

namespace ne::train {

// What every node of one run sees.
struct RunContext {
  std::string what;                    // the config file (prefixes errors)
  PipelineConfig pc;
  std::filesystem::path root;          // the run directory
  std::shared_ptr<data::Dataset> ds;   // the dataset (made by the pipeline's first step)
  std::string labels;                  // the noisy label file ("" = clean labels)
  TrainConfig base;                    // dataset, labels, out = root, the config's train section
  ProcessContext process;              // the processes of the run (Pipeline: ProcessContext::of_process())
  bool fresh = false;                  // --fresh
  std::set<std::string> ran;           // nodes already run (fresh if asked) in this invocation
  // --fresh applies to a node only until it has run once in this invocation (e.g. in a child)
  bool fresh_for(const std::string& node) const { return fresh && ran.count(node) == 0; }
};

// What a node hands to the nodes after it and to the summary.
struct StageResult {
  nlohmann::json result;                 // its result.json (or what it computed)
  std::vector<nlohmann::json> rows;      // its rows of summary.json's table, in order
  std::map<std::string, double> wall_s;  // this sitting's wall time (stage name -> seconds)
  nlohmann::json summary = nlohmann::json::object();  // keys it adds to summary.json
  std::filesystem::path expert;          // the expert checkpoint it made, if any
  std::filesystem::path test_scores;     // its expert's test logits (.npy), if any
  std::optional<double> noise_rate_estimate;  // co-teaching with method.forget_rate "auto"
  std::vector<std::int64_t> clean;       // select: the clean set
  // a method's final model (ce, sop, their +pretrain rows, NoiseEraSAR): its name and its chosen
  // checkpoint's accuracy on the noisy validation split, for the summary's verdict
  std::string candidate;
  std::optional<double> val_acc;
  // the same at the last epoch (its checkpoint net<k>_last.pt): the verdict's on a small split
  std::optional<double> val_acc_last;
  std::filesystem::path expert_last;
};
using StageResults = std::map<std::string, StageResult>;

class StageNode {
 public:
  StageNode(std::string name, std::vector<std::string> inputs, bool trains)
      : name_(std::move(name)), inputs_(std::move(inputs)), trains_(trains) {}
  virtual ~StageNode() = default;
  const std::string& name() const { return name_; }
  const std::vector<std::string>& inputs() const { return inputs_; }
  // A training stage: `run --jobs` may run it in a child process. The others (ensemble, select)
  // are cheap and run in the pipeline's own process.
  bool trains() const { return trains_; }
  // Where the node stands, from its directory (and its inputs' files) alone; nothing runs.
  virtual StageStatus status(const RunContext& ctx) const = 0;
  // Runs the node (or reads its result back when it is done); `in` holds its inputs' results.
  virtual StageResult run(RunContext& ctx, const StageResults& in) = 0;

 private:
  std::string name_;
  std::vector<std::string> inputs_;
  bool trains_;
};

// A summary row {"method", "modality", "top1", "top5", "selected"} from an evaluation's JSON.
nlohmann::json summary_row(const std::string& method, const std::string& modality, const nlohmann::json& eval,
                           const std::string& selected);

}  // namespace ne::train
