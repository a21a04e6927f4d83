// The CM-MoE stage: the gate (and, with moe.unfreeze_experts, the experts) on the clean set. Its
// identity is its training config and MoE options (moe_config.json); its inputs are the three
// experts and the clean set, so a retrained expert or a new selection reruns it.
#include <torch/torch.h>

#include "train/pipeline/moe_finetuner.h"
#include "train/pipeline/stage_nodes.h"

namespace ne::train {
namespace {

class MoeNode : public StageNode {
 public:
  MoeNode(const RunContext& ctx, std::vector<std::string> coteach) : StageNode("moe", with_select(coteach), true) {
    cfg_ = moe_defaults(ctx.base);
    cfg_.name = "moe";
    cfg_.merge_json(ctx.pc.moe.train, ctx.what + ": moe.train");
    mc_ = ctx.pc.moe.options;
    mc_.joint = ctx.root / coteach.at(0) / "expert.pt";
    mc_.bone = ctx.root / coteach.at(1) / "expert.pt";
    mc_.motion = ctx.root / coteach.at(2) / "expert.pt";
    stage_.name = cfg_.name;
    stage_.dir = ctx.root / cfg_.name;
    stage_.identity = moe_identity(cfg_, mc_);
    stage_.identity_file = "moe_config.json";
    stage_.complete = complete_moe_identity;
    stage_.inputs = {mc_.joint, mc_.bone, mc_.motion, ctx.root / "select" / "clean_indices.npy"};
  }
  StageStatus status(const RunContext& ctx) const override {
    for (const auto& in : stage_.inputs)
      if (!std::filesystem::exists(in)) return {StageStatus::start, "after its inputs"};
    return stage_status(stage_, ctx.fresh_for(name()));
  }
  StageResult run(RunContext& ctx, const StageResults& in) override {
    const auto& clean = in.at("select").clean;
    StageResult r;
    r.result = run_stage(stage_, ctx.fresh_for(name()), [&](const RunOptions& ro) { return MoeFineTuner(cfg_, mc_, clean).run(ro); });
    r.wall_s["moe"] = r.result.value("wall_s", 0.0);
    r.rows.push_back(summary_row("noiseerasar", "joint+bone+motion", r.result["best_val"], "best-val"));
    r.rows.push_back(summary_row("noiseerasar", "joint+bone+motion", r.result["last"], "last"));
    r.summary["noiseerasar_selected"] = r.result["selected"];
    r.candidate = "noiseerasar";
    r.expert = stage_.dir / "expert.pt";
    r.val_acc = chosen_val_acc(r.result);
    set_last_epoch(r, r.result, stage_.dir);
    const auto& g = r.result["gate_weights_test"];
    r.summary["gate_weights_test"] = {{"joint", g["joint"]}, {"bone", g["bone"]}, {"motion", g["motion"]}};
    return r;
  }

 private:
  static std::vector<std::string> with_select(std::vector<std::string> v) {
    v.push_back("select");
    return v;
  }
  TrainConfig cfg_;
  MoeConfig mc_;
  Stage stage_;
};

}  // namespace

std::unique_ptr<StageNode> make_moe_node(const RunContext& ctx, std::vector<std::string> coteach_nodes) {
  return std::make_unique<MoeNode>(ctx, std::move(coteach_nodes));
}

}  // namespace ne::train
