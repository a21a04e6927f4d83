// The graph of a run config (stage_nodes.h).
#include <torch/torch.h>

#include <algorithm>

#include "train/pipeline/stage_nodes.h"

namespace ne::train {

StageGraph build_stage_graph(const RunContext& ctx) {
  const auto& pc = ctx.pc;
  StageGraph g;
  TrainConfig ce = ctx.base;
  ce.name = "ce-joint";
  ce.method.name = MethodKind::ce;
  ce.modality = data::Modality::joint;
  ce.merge_json(pc.baseline, ctx.what + ": baseline");
  if (pc.runs(RunMethod::ce)) g.add(make_train_node(ce, "ce"));

  BaselinesSection bl = pc.baselines.value_or(BaselinesSection{});
  for (const auto m : pc.baseline_methods()) {
    if (m == BaselineKind::npc) {
      g.add(make_npc_node(bl.npc, ctx.base));
      continue;
    }
    TrainConfig sop = ctx.base;
    sop.name = "sop-joint";
    sop.method.name = MethodKind::sop;
    sop.modality = data::Modality::joint;
    sop.merge_json(bl.sop, ctx.what + ": baselines.sop");
    g.add(make_train_node(sop, "sop"));
  }
  if (!pc.runs(RunMethod::noiseerasar)) return g;

  std::vector<std::string> coteach;
  for (const auto m : pc.modalities) {
    const std::string name = data::modality_name(m);
    TrainConfig ct = ctx.base;
    ct.name = "coteach-" + name;
    ct.method.name = MethodKind::coteach;
    ct.modality = m;
    ct.merge_json(pc.coteach, ctx.what + ": coteach");
    g.add(make_coteach_node(ct, name));
    coteach.push_back(ct.name);
  }
  g.add(make_ensemble_node(coteach));
  g.add(make_select_node(coteach));
  g.add(make_moe_node(ctx, coteach));
  return g;
}

}  // namespace ne::train
