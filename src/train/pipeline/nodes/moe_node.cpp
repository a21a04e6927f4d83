// The CM-MoE stage: the gate (and, with moe.unfreeze_experts, the experts) on the clean set. Its
// identity is its training config and MoE options (moe_config.json); its inputs are the experts
// (one co-teaching stage per modality of the run) and the clean set, so a retrained expert or a
// new selection reruns it.
#include <torch/torch.h>

#include "common/error.h"
#include "common/log.h"
#include "train/select/selector.h"
#include "train/pipeline/moe_finetuner.h"
#include "train/pipeline/stage_nodes.h"

namespace ne::train {
namespace {

class MoeNode : public StageNode {
 public:
  MoeNode(const RunContext& ctx, std::vector<std::string> coteach, std::string name, std::string method,
          const MoeSection& section)
      : StageNode(name, with_select(coteach), true), method_(std::move(method)) {
    cfg_ = moe_defaults(ctx.base);
    cfg_.name = name;
    cfg_.merge_json(section.train, ctx.what + ": moe.train");
    mc_ = section.options;
    NE_CHECK(coteach.size() == ctx.pc.modalities.size(), Error, "moe: {} expert stages for {} modalities",
             coteach.size(), ctx.pc.modalities.size());
    for (std::size_t k = 0; k < coteach.size(); ++k)
      mc_.experts.set(ctx.pc.modalities[k], ctx.root / coteach[k] / "expert.pt");
    stage_.name = cfg_.name;
    stage_.dir = ctx.root / cfg_.name;
    stage_.identity = moe_identity(cfg_, mc_);
    stage_.identity_file = "moe_config.json";
    stage_.complete = complete_moe_identity;
    stage_.inputs = mc_.experts.values();
    stage_.inputs.push_back(ctx.root / "select" / "clean_indices.npy");
  }
  StageStatus status(const RunContext& ctx) const override {
    for (const auto& in : stage_.inputs)
      if (!std::filesystem::exists(in)) return {StageStatus::start, "after its inputs"};
    return stage_status(stage_, ctx.fresh_for(name()));
  }
  StageResult run(RunContext& ctx, const StageResults& in) override {
    const auto& clean = in.at("select").clean;
    MoeFineTuner::Residual res;
    if (mc_.forget_residual || mc_.correct_residual) {
      const double rate = residual_rate(in.at("select"));
      if (mc_.forget_residual) res.forget_rate = rate;
      if (mc_.correct_residual) res.noise_correction = rate;
    }
    StageResult r;
    r.result = run_stage(stage_, ctx.fresh_for(name()), ctx.process, [&](const RunOptions& ro) {
      if (res.forget_rate)
        NE_LOG_INFO("[run] stage {}: small-loss fine-tuning forgets {:.3f} of each batch (the wrong labels the "
                    "selection's noise rate leaves in its clean set of {})", name(), *res.forget_rate, clean.size());
      if (res.noise_correction)
        NE_LOG_INFO("[run] stage {}: forward loss correction for symmetric noise at {:.3f} (the wrong labels the "
                    "selection's noise rate leaves in its clean set of {})", name(), *res.noise_correction,
                    clean.size());
      return MoeFineTuner(cfg_, mc_, clean, res).run(ro);
    });
    if (res.forget_rate) r.summary[method_ + "_forget_rate"] = *res.forget_rate;
    if (res.noise_correction) r.summary[method_ + "_noise_correction"] = *res.noise_correction;
    r.wall_s[name()] = r.result.value("wall_s", 0.0);
    r.rows.push_back(summary_row(method_, mc_.experts.names(), r.result["best_val"], "best-val"));
    r.rows.push_back(summary_row(method_, mc_.experts.names(), r.result["last"], "last"));
    r.summary[method_ + "_selected"] = r.result["selected"];
    r.candidate = method_;
    r.expert = stage_.dir / "expert.pt";
    r.val_acc = chosen_val_acc(r.result);
    set_last_epoch(r, r.result, stage_.dir);
    auto& g = r.summary[method_ == "noiseerasar" ? std::string("gate_weights_test") : method_ + "_gate_weights_test"];  // the means, without the per-class rows
    for (const auto m : mc_.experts.modalities()) {
      const char* n = data::modality_name(m);
      g[n] = r.result["gate_weights_test"][n];
    }
    return r;
  }

 private:
  // moe.forget_residual / correct_residual: the wrong labels the selection's noise rate (1 - keep)
  // leaves in the clean set
  double residual_rate(const StageResult& select) const {
    const auto& rep = select.result;
    NE_CHECK(rep.contains("keep") && rep.contains("scored"), Error,
             "{}: moe.{} needs the selection's keep and scored in select_report.json", name(),
             mc_.forget_residual ? "forget_residual" : "correct_residual");
    return residual_noise_rate(rep.at("scored").get<std::int64_t>(), 1.0 - rep.at("keep").get<double>(),
                               static_cast<std::int64_t>(select.clean.size()));
  }
  static std::vector<std::string> with_select(std::vector<std::string> v) {
    v.push_back("select");
    return v;
  }
  std::string method_;
  TrainConfig cfg_;
  MoeConfig mc_;
  Stage stage_;
};

}  // namespace

std::unique_ptr<StageNode> make_moe_node(const RunContext& ctx, std::vector<std::string> expert_nodes, std::string name,
                                         std::string method, const MoeSection* section) {
  return std::make_unique<MoeNode>(ctx, std::move(expert_nodes), std::move(name), std::move(method),
                                   section ? *section : ctx.pc.moe);
}

}  // namespace ne::train
