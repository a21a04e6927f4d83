// The score ensemble of the co-teaching experts (the paper's "Cross-training + ensemble" row):
// the config's fixed weights, and with ensemble.choose "val" also weights chosen on the noisy
// validation split. Cheap: recomputed on every run.
#include <torch/torch.h>

#include "data/per_modality.h"
#include "train/engine/evaluator.h"
#include "train/pipeline/ensemble.h"
#include "train/pipeline/stage_nodes.h"

namespace ne::train {
namespace {

class EnsembleNode : public StageNode {
 public:
  explicit EnsembleNode(std::vector<std::string> coteach) : StageNode("ensemble", std::move(coteach), false) {}
  StageStatus status(const RunContext&) const override { return {StageStatus::start, "recomputed on every run (cheap)"}; }
  StageResult run(RunContext& ctx, const StageResults& in) override {
    const auto& ds = *ctx.ds;
    const auto& test = ds.split("test");
    std::vector<torch::Tensor> scores;
    std::vector<std::string> modalities;
    for (const auto& m : ctx.pc.modalities) modalities.emplace_back(data::modality_name(m));
    for (const auto& name : inputs())
      scores.push_back(load_scores(in.at(name).test_scores, test.size(), ds.meta().num_classes));
    const std::vector<double>& weights = ctx.pc.ensemble.weights;
    nlohmann::json choice = {{"choose", ctx.pc.ensemble.choose}, {"prior", weights}};
    std::vector<std::pair<std::string, std::vector<double>>> ensembles = {{"ensemble", weights}};
    if (ctx.pc.ensemble.choose == EnsembleChoice::val)  // the fixed-weight row stays (the paper's ablation)
      ensembles.push_back({"ensemble-val", choose_stream_weights(ctx.root, modalities, ds, ctx.labels, weights, choice)});
    const std::string mods = data::modality_names(ctx.pc.modalities);  // "joint+bone+motion"
    StageResult r;
    for (const auto& [method, w] : ensembles) {
      auto fused = ensemble_scores(scores, w);
      auto m = score_tensor_metrics(fused, torch::tensor(test.labels(), torch::kLong), ds.meta().num_classes);
      if (ctx.process.writes()) write_scores(ctx.root / (method == "ensemble" ? "ensemble_scores.npy" : "ensemble_val_scores.npy"), fused);
      auto row = summary_row(method, mods, m.to_json(), to_string(ctx.base.expert_checkpoint));
      row["weights"] = w;
      if (method != "ensemble") row["weights_choice"] = choice;
      r.rows.push_back(row);
    }
    return r;
  }
};

}  // namespace

std::unique_ptr<StageNode> make_ensemble_node(std::vector<std::string> coteach_nodes) {
  return std::make_unique<EnsembleNode>(std::move(coteach_nodes));
}

}  // namespace ne::train
