#include <torch/torch.h>

#include "train/pipeline/baselines_stage.h"
#include "train/pipeline/stage_runner.h"


#include "common/error.h"
#include "common/log.h"
#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "train/engine/device.h"
#include "train/baselines/npc/npc_run.h"

namespace ne::train {
namespace {

nlohmann::json row(const std::string& method, const nlohmann::json& eval, const std::string& selected) {
  return {{"method", method}, {"modality", "joint"}, {"top1", eval.at("top1")}, {"top5", eval.at("top5")},
          {"selected", selected}};
}

nlohmann::json sop_stage(const BaselinesSection& sec, const TrainConfig& base, bool fresh, const std::string& what) {
  TrainConfig c = base;
  c.name = "sop-joint";
  c.method.name = MethodKind::sop;
  c.modality = data::Modality::joint;
  c.merge_json(sec.sop, what + ": baselines.sop");
  return run_train_stage(c, fresh, [&](const RunOptions& ro) { return run_training(c, ro); });
}

nlohmann::json npc_stage(const BaselinesSection& sec, const TrainConfig& base, const std::filesystem::path& ce_expert,
                         bool fresh) {
  NpcConfig c = sec.npc.npc;
  c.ckpt = ce_expert.string();
  c.base = base;
  c.base.modality = data::Modality::joint;
  c.out = std::filesystem::path(base.out) / "npc-joint";
  if (sec.npc.batch_size > 0) c.base.batch_size = c.base.test_batch_size = sec.npc.batch_size;
  Stage st;
  st.name = "npc-joint";
  st.dir = c.out;
  st.identity = c.to_json();
  st.identity_file = "npc_config.json";
  st.inputs = {ce_expert};
  return run_stage(st, fresh, [&](const RunOptions& ro) {
    TrainOutcome o;
    o.run_dir = c.out;
    o.result = run_npc(c, ro);
    return o;
  });
}

}  // namespace

nlohmann::json run_baselines_stage(const BaselinesSection& sec, const TrainConfig& base,
                                   const std::filesystem::path& ce_expert, bool fresh, const std::string& what) {
  auto rows = nlohmann::json::array();
  for (const auto m : sec.methods) {
    if (m == BaselineKind::sop) {
      auto r = sop_stage(sec, base, fresh, what);
      rows.push_back(row("sop", r["best_val"], "best-val"));
      rows.back()["wall_s"] = r.value("wall_s", 0.0);
      rows.push_back(row("sop", r["last"], "last"));
    } else {
      auto r = npc_stage(sec, base, ce_expert, fresh);
      rows.push_back(row("npc", r["npc"], "ce-joint best-val + npc"));
    }
  }
  return rows;
}

}  // namespace ne::train
