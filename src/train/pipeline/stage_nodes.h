#pragma once
// The nodes of `noiseerasar run` (stage_node.h), one factory each; build_stage_graph puts them
// together from a run config.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "train/pipeline/stage_graph.h"
#include "train/pipeline/stage_node.h"

namespace ne::train {

// A training stage. Its node name is `spec.node` (default: cfg.name); its rows: best-val and last
// of `method` (ce-joint, sop-joint, ce-pretrain-joint, ...), its expert as "coteach", or none
// (pretrain). `input_files` (e.g. an init_from encoder) rerun it when newer; `patch` (given)
// completes the config from the run's files before the stage's status or run (e.g. a forget rate
// from the kNN estimate); it returns false while those files are not there yet.
struct TrainNodeSpec {
  enum class Rows { best_and_last, expert, none } rows = Rows::best_and_last;
  std::string node;
  std::string method;  // the rows' method
  std::vector<std::string> inputs;
  std::vector<std::filesystem::path> input_files;
  std::function<bool(TrainConfig&, const RunContext&)> patch;
  bool wait_for_lock = false;  // a shared folder (pretrain): wait while another run writes it
  std::vector<std::string> outputs;  // the files that make it done; empty: result.json and expert.pt
  bool candidate = true;  // rows best_and_last: a candidate of the summary's verdict
  // what the Trainer gets beyond the config (given): e.g. the semi-supervised round's labels and
  // subset, read from the run's files; absent: run_training's (the config's method and labels)
  std::function<TrainSetup(const TrainConfig&, const RunContext&)> setup;
};
std::unique_ptr<StageNode> make_train_node(TrainConfig cfg, TrainNodeSpec spec);
// ce-joint / sop-joint style: rows best-val and last as `method`
std::unique_ptr<StageNode> make_train_node(TrainConfig cfg, std::string method, std::vector<std::string> inputs = {});
// The label-free pretraining of one modality's encoder (rows none; node pretrain-<modality>) in
// the shared folder (PretrainSection); the config: pretrain_stage_config.
TrainConfig pretrain_stage_config(const RunContext& ctx, data::Modality m);

std::unique_ptr<StageNode> make_pretrain_node(const RunContext& ctx, data::Modality m);
// Its encoder file.
std::filesystem::path pretrained_encoder(const RunContext& ctx, data::Modality m);
// The kNN label agreement of the run's labels in each pretrained embedding and the kNN
// noise-rate estimate (knn/agreement_<modality>.npy, knn/report.json); reused while current (its status).
std::unique_ptr<StageNode> make_knn_node(const RunContext& ctx, std::vector<std::string> pretrain_nodes);
std::filesystem::path knn_agreement_file(const RunContext& ctx, data::Modality m);
// pretrain.relabel: the label file the knn node writes (in the dataset's labels/, named after the
// run's labels and a hash of the encoders and the propagation's options) and trains
// ce-pretrain-relabel-joint on.
std::string relabel_label_name(const RunContext& ctx);
std::filesystem::path relabel_label_file(const RunContext& ctx);
// The forget rate from the kNN noise-rate estimate knn/report.json holds, clamped to [0, 0.95]
// (nullopt: not there yet).
std::optional<double> knn_forget_rate(const RunContext& ctx);
// Whether co-teaching's tau and the selector's keep come from that estimate: pretrain.forget_rate_from_knn,
// or coteach's method.forget_rate "knn", or "auto" with pretrain.coteach (as `train --forget-rate auto
// --init-from`). "knn" without a pretrain section: ConfigError.
bool forget_rate_from_knn(const RunContext& ctx, const ForgetRate& coteach_rate);
// NPC's post-hoc calibration of the ce-joint expert.
std::unique_ptr<StageNode> make_npc_node(const NpcSection& sec, const TrainConfig& base);
// The fixed-weight (and, with ensemble.choose "val", validation-chosen) score ensemble of the
// co-teaching experts: recomputed on every run (cheap).
std::unique_ptr<StageNode> make_ensemble_node(std::vector<std::string> coteach_nodes);
// The global selection over the co-teaching experts.
std::unique_ptr<StageNode> make_select_node(std::vector<std::string> coteach_nodes);
// The CM-MoE on the clean set, with the three experts: node `name`, rows `method` (a candidate of
// the verdict); the semi-supervised round's second one is ("moe-semi", "noiseerasar+semi").
// `section`: its recipe (default: the run's moe section).
std::unique_ptr<StageNode> make_moe_node(const RunContext& ctx, std::vector<std::string> expert_nodes,
                                         std::string name = "moe", std::string method = "noiseerasar",
                                         const MoeSection* section = nullptr);
// A TrainSetup (TrainNodeSpec::setup) whose validation hold-out is drawn by and scored on the
// run's labels while the method learns from the config's label file (ce+pretrain+relabel).
TrainSetup validated_on_run_labels(const TrainConfig& c, const RunContext& ctx);
// The semi-supervised round (PipelineConfig::semi, pipeline/pseudo_labels.h): the "pseudo" node
// (the MoE's pseudo-labels for the rejected samples, pseudo/pseudo_labels.npy), one
// "semi-<modality>" training stage per modality and the moe-semi CM-MoE over them.
void add_semi_stages(StageGraph& g, const RunContext& ctx, const TrainConfig& ce);

// The noisy-validation accuracy of the checkpoint a training stage's result.json reports as its
// model (nets[expert_net]: best_val, or final_val when it selected the last epoch).
std::optional<double> chosen_val_acc(const nlohmann::json& result);
// A candidate's validation accuracy at the last epoch and its last-epoch checkpoint in `dir`.
void set_last_epoch(StageResult& r, const nlohmann::json& result, const std::filesystem::path& dir);

// The graph of a run config: ce-joint, the baselines, co-teaching per modality, ensemble, select,
// moe (the groups the config runs), in the order of summary.md's rows.
StageGraph build_stage_graph(const RunContext& ctx);

}  // namespace ne::train
