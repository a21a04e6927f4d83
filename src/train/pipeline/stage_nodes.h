#pragma once
// The nodes of `noiseerasar run` (stage_node.h), one factory each; build_stage_graph puts them
// together from a run config.
#include <memory>
#include <string>
#include <vector>

#include "train/pipeline/stage_graph.h"
#include "train/pipeline/stage_node.h"

namespace ne::train {

// A training stage of cfg (cfg.name is the node's name): ce-joint and sop-joint (rows: best-val
// and last as `method`), or a co-teaching pair (row: its expert, as "coteach").
std::unique_ptr<StageNode> make_train_node(TrainConfig cfg, std::string method, std::vector<std::string> inputs = {});
std::unique_ptr<StageNode> make_coteach_node(TrainConfig cfg, std::string modality);
// NPC's post-hoc calibration of the ce-joint expert.
std::unique_ptr<StageNode> make_npc_node(const NpcSection& sec, const TrainConfig& base);
// The fixed-weight (and, with ensemble.choose "val", validation-chosen) score ensemble of the
// co-teaching experts: recomputed on every run (cheap).
std::unique_ptr<StageNode> make_ensemble_node(std::vector<std::string> coteach_nodes);
// The global selection over the co-teaching experts.
std::unique_ptr<StageNode> make_select_node(std::vector<std::string> coteach_nodes);
// The CM-MoE on the clean set, with the three experts.
std::unique_ptr<StageNode> make_moe_node(const RunContext& ctx, std::vector<std::string> coteach_nodes);

// The graph of a run config: ce-joint, the baselines, co-teaching per modality, ensemble, select,
// moe (the groups the config runs), in the order of summary.md's rows.
StageGraph build_stage_graph(const RunContext& ctx);

}  // namespace ne::train
