// The graph of a run config (stage_nodes.h).
#include <torch/torch.h>

#include <algorithm>

#include "train/pipeline/stage_nodes.h"

namespace ne::train {

namespace {

// ce-joint / sop-joint, and with pretraining their +pretrain rows (the same warm start as the method)
void add_single_net_stages(StageGraph& g, const RunContext& ctx, TrainConfig c, const std::string& method) {
  const bool pt = ctx.pc.pretrain && ctx.pc.pretrain->baselines;
  g.add(make_train_node(c, method));
  if (!pt) return;
  TrainNodeSpec spec;
  spec.node = method + "-pretrain-joint";
  spec.method = method + "+pretrain";
  spec.inputs = {"pretrain-joint"};
  spec.input_files = {pretrained_encoder(ctx, data::Modality::joint)};
  c.name = spec.node;
  c.init_from = spec.input_files[0].string();
  g.add(make_train_node(c, std::move(spec)));
}

// ce+pretrain+relabel: ce warm-started from the joint encoder, trained on the knn node's labels
// corrected by label propagation. A verdict candidate: its validation hold-out is drawn by and
// scored on the run's labels (validated_on_run_labels), the same split as the others'. (Until
// 2026-12-24 it carried the corrected labels and was no candidate; the description, part of the
// stage's identity, makes a stage trained that way rerun.)
void add_relabel_stage(StageGraph& g, const RunContext& ctx, TrainConfig c) {
  TrainNodeSpec spec;
  spec.node = "ce-pretrain-relabel-joint";
  spec.method = "ce+pretrain+relabel";
  spec.inputs = {"pretrain-joint", "knn"};
  spec.input_files = {pretrained_encoder(ctx, data::Modality::joint), relabel_label_file(ctx)};
  spec.setup = validated_on_run_labels;
  c.description = "ce+pretrain+relabel: trained on the corrected labels, validated on the run's labels";
  c.name = spec.node;
  c.init_from = spec.input_files[0].string();
  c.labels = relabel_label_name(ctx);
  g.add(make_train_node(c, std::move(spec)));
}

}  // namespace

StageGraph build_stage_graph(const RunContext& ctx) {
  const auto& pc = ctx.pc;
  StageGraph g;
  if (pc.pretrain)
    for (const auto m : pc.modalities) g.add(make_pretrain_node(ctx, m));
  std::vector<std::string> pretrain_nodes;
  for (const auto m : pc.modalities) pretrain_nodes.push_back(std::string("pretrain-") + data::modality_name(m));
  if (pc.pretrain) g.add(make_knn_node(ctx, pretrain_nodes));

  TrainConfig ce = ctx.base;
  ce.name = "ce-joint";
  ce.method.name = MethodKind::ce;
  ce.modality = data::Modality::joint;
  ce.merge_json(pc.baseline, ctx.what + ": baseline");
  if (pc.runs(RunMethod::ce)) add_single_net_stages(g, ctx, ce, "ce");
  if (pc.runs(RunMethod::ce) && pc.pretrain && pc.pretrain->relabel) add_relabel_stage(g, ctx, ce);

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
    add_single_net_stages(g, ctx, sop, "sop");
  }
  if (!pc.runs(RunMethod::noiseerasar)) return g;

  std::vector<std::string> coteach;
  const bool warm = pc.pretrain && pc.pretrain->coteach;
  bool knn_rate = false;
  for (const auto m : pc.modalities) {
    const std::string name = data::modality_name(m);
    TrainConfig ct = ctx.base;
    ct.name = "coteach-" + name;
    ct.method.name = MethodKind::coteach;
    ct.modality = m;
    ct.merge_json(pc.coteach, ctx.what + ": coteach");
    knn_rate = forget_rate_from_knn(ctx, ct.method.forget_rate);
    TrainNodeSpec spec;
    spec.rows = TrainNodeSpec::Rows::expert;
    spec.method = "coteach";
    if (warm) {
      ct.init_from = pretrained_encoder(ctx, m).string();
      spec.inputs.push_back("pretrain-" + name);
      spec.input_files.push_back(ct.init_from);
    }
    const bool knn_rank = pc.pretrain && pc.pretrain->coteach_knn > 0;
    if (knn_rank) {  // the per-batch pick also asks the label-free neighbours
      ct.method.small_loss_knn = knn_agreement_file(ctx, m).string();
      ct.method.knn_weight = pc.pretrain->coteach_knn;
      ct.method.knn_k = pc.pretrain->knn_k;
    }
    if (knn_rank && !knn_rate) spec.inputs.push_back("knn");
    if (knn_rate) {  // tau = the kNN estimate, known once the knn node has run
      spec.inputs.push_back("knn");
      spec.patch = [](TrainConfig& c, const RunContext& x) {
        const auto r = knn_forget_rate(x);
        if (!r) return false;
        c.method.forget_rate.kind = ForgetRate::Kind::given;
        c.method.forget_rate.value = *r;
        return true;
      };
    }
    g.add(make_train_node(ct, std::move(spec)));
    coteach.push_back(ct.name);
  }
  g.add(make_ensemble_node(coteach));
  auto select_inputs = coteach;
  if (pc.pretrain && (pc.select.criterion != SelectCriterion::loss || knn_rate)) select_inputs.push_back("knn");
  g.add(make_select_node(select_inputs));
  g.add(make_moe_node(ctx, coteach));
  if (pc.semi) add_semi_stages(g, ctx, ce);
  return g;
}

}  // namespace ne::train
