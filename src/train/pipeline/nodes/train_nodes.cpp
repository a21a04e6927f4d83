// The training nodes: ce-joint / sop-joint (one network, rows best-val and last), co-teaching per
// modality (a pair, its expert's row) and NPC's calibration of the ce-joint expert.
#include <torch/torch.h>

#include "train/baselines/npc/npc_run.h"
#include "train/engine/trainer.h"
#include "train/pipeline/stage_nodes.h"

namespace ne::train {
namespace {

class TrainNode : public StageNode {
 public:
  TrainNode(TrainConfig cfg, std::string method, std::vector<std::string> inputs, std::string modality, bool coteach)
      : StageNode(cfg.name, std::move(inputs), true),
        cfg_(std::move(cfg)), method_(std::move(method)), modality_(std::move(modality)), coteach_(coteach) {}
  StageStatus status(const RunContext& ctx) const override { return stage_status(train_stage(cfg_), ctx.fresh_for(name())); }
  StageResult run(RunContext& ctx, const StageResults&) override {
    StageResult r;
    r.result = run_train_stage(cfg_, ctx.fresh_for(name()), [&](const RunOptions& ro) { return run_training(cfg_, ro); });
    r.wall_s[name()] = r.result.value("wall_s", 0.0);
    const auto dir = std::filesystem::path(cfg_.out) / cfg_.name;
    r.expert = dir / "expert.pt";
    r.test_scores = dir / "test_scores.npy";
    if (coteach_) {
      r.rows.push_back(summary_row(method_, modality_, r.result["expert"], r.result["selected"]));
      if (r.result.contains("noise_rate_estimate")) r.noise_rate_estimate = r.result["noise_rate_estimate"]["value"].get<double>();
    } else {
      r.rows.push_back(summary_row(method_, modality_, r.result["best_val"], "best-val"));
      r.rows.push_back(summary_row(method_, modality_, r.result["last"], "last"));
    }
    return r;
  }

 private:
  TrainConfig cfg_;
  std::string method_, modality_;
  bool coteach_;
};

class NpcNode : public StageNode {
 public:
  NpcNode(const NpcSection& sec, const TrainConfig& base) : StageNode("npc-joint", {"ce-joint"}, true) {
    c_ = sec.npc;
    c_.ckpt = (std::filesystem::path(base.out) / "ce-joint" / "expert.pt").string();
    c_.base = base;
    c_.base.modality = data::Modality::joint;
    c_.out = std::filesystem::path(base.out) / "npc-joint";
    if (sec.batch_size > 0) c_.base.batch_size = c_.base.test_batch_size = sec.batch_size;
  }
  StageStatus status(const RunContext& ctx) const override { return stage_status(stage(), ctx.fresh_for(name())); }
  StageResult run(RunContext& ctx, const StageResults&) override {
    StageResult r;
    r.result = run_stage(stage(), ctx.fresh_for(name()), [&](const RunOptions& ro) {
      TrainOutcome o;
      o.run_dir = c_.out;
      o.result = run_npc(c_, ro);
      return o;
    });
    r.rows.push_back(summary_row("npc", "joint", r.result["npc"], "ce-joint best-val + npc"));
    return r;
  }

 private:
  Stage stage() const {
    Stage st;
    st.name = name();
    st.dir = c_.out;
    st.identity = c_.to_json();
    st.identity_file = "npc_config.json";
    st.inputs = {c_.ckpt};
    return st;
  }
  NpcConfig c_;
};

}  // namespace

std::unique_ptr<StageNode> make_train_node(TrainConfig cfg, std::string method, std::vector<std::string> inputs) {
  const std::string modality = data::modality_name(cfg.modality);
  return std::make_unique<TrainNode>(std::move(cfg), std::move(method), std::move(inputs), modality, false);
}

std::unique_ptr<StageNode> make_coteach_node(TrainConfig cfg, std::string modality) {
  return std::make_unique<TrainNode>(std::move(cfg), "coteach", std::vector<std::string>{}, std::move(modality), true);
}

std::unique_ptr<StageNode> make_npc_node(const NpcSection& sec, const TrainConfig& base) {
  return std::make_unique<NpcNode>(sec, base);
}

}  // namespace ne::train
