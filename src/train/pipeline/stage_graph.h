#pragma once
// The stages of one `noiseerasar run` as a graph (nodes: stage_node.h). Nodes run in the order
// they were added (every input before its users); a done node is read back, not rerun.
// `--jobs J` first runs the training nodes that are ready (inputs done) J at a time as child
// processes (`run --only-stage NAME`, common/job_pool.h), then the ordinary pass finds them done.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/job_pool.h"
#include "train/pipeline/stage_node.h"

namespace ne::train {

class StageGraph {
 public:
  // Inputs must name nodes added before (ConfigError otherwise).
  void add(std::unique_ptr<StageNode> n);
  const StageNode* find(const std::string& name) const;
  std::vector<std::string> names() const;
  // Every node's state ("done", "stale: why", "to run: why"), its inputs, one line each.
  // `unrun`: every node "to run: <unrun>" without asking its status (a dataset not made yet)
  std::string describe(const RunContext& ctx, const std::string& unrun = "") const;
  // Runs every node (or reads it back), in order; results by node name.
  StageResults run_all(RunContext& ctx);
  // Runs one node whose training inputs are done (reading its inputs back); ConfigError naming
  // the node otherwise.
  StageResult run_one(RunContext& ctx, const std::string& name);
  // The ready training nodes, `jobs` at a time in child processes made by `job(name, threads)`,
  // `threads` split between them, until at most one is left to run (which the ordinary pass runs
  // with every thread); a cheap node whose inputs are done meanwhile runs here at once. Throws ne::Error naming the failed nodes and their logs, or when a Ctrl-C
  // stopped them (each keeps its checkpoint).
  void run_in_children(RunContext& ctx, int jobs, int threads, const std::function<Job(const std::string&, int)>& job);

 private:
  StageResult run_node(RunContext& ctx, StageNode& n);
  StageNode* find_mutable(const std::string& name);
  std::vector<std::unique_ptr<StageNode>> nodes_;
  StageResults done_;  // the results of the nodes run (or read back) so far
};

}  // namespace ne::train
