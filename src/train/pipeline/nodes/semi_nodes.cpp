// The semi-supervised round (PipelineConfig::semi): the pseudo node labels the rejected training
// samples the CM-MoE is confident about (pipeline/pseudo_labels.h), one ce stage per modality
// learns from the clean set plus those (the run's validation hold-out and labels kept), and a
// second CM-MoE (moe-semi) fuses them.
#include <torch/torch.h>

#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "train/engine/loaders.h"
#include "train/methods/factory.h"
#include "train/pipeline/pseudo_labels.h"
#include "train/pipeline/stage_nodes.h"

namespace ne::train {
namespace {

std::filesystem::path pseudo_file(const RunContext& ctx) { return ctx.root / "pseudo" / "pseudo_labels.npy"; }

class PseudoNode : public StageNode {
 public:
  PseudoNode() : StageNode("pseudo", {"moe", "select"}, false) {}
  StageStatus status(const RunContext& ctx) const override {
    const auto out = pseudo_file(ctx);
    for (const auto& in : inputs_of(ctx))
      if (!std::filesystem::exists(in)) return {StageStatus::start, "after its inputs"};
    if (ctx.fresh_for(name())) return {StageStatus::start, "--fresh"};
    const auto rep = ctx.root / "pseudo" / "pseudo_report.json";
    if (!std::filesystem::exists(out) || !std::filesystem::exists(rep)) return {StageStatus::start, "not run yet"};
    for (const auto& in : inputs_of(ctx))
      if (std::filesystem::last_write_time(in) > std::filesystem::last_write_time(out))
        return {StageStatus::start, fmt::format("{} is newer", in.string())};
    const auto stored = json::read_file(rep);
    if (stored.value("threshold", -1.0) != ctx.pc.semi->threshold) return {StageStatus::start, "semi.threshold changed"};
    if (stored.value("refurbish", false) != ctx.pc.semi->refurbish) return {StageStatus::start, "semi.refurbish changed"};
    return {StageStatus::done, ""};
  }
  StageResult run(RunContext& ctx, const StageResults& in) override {
    StageResult r;
    if (status(ctx).kind == StageStatus::done) {
      NE_LOG_INFO("[run] stage pseudo: done already, skipped");
      r.result = json::read_file(ctx.root / "pseudo" / "pseudo_report.json");
    } else {
      r.result = make_pseudo_labels(ctx.base, ctx.root / "moe" / "expert.pt", in.at("select").clean, ctx.pc.semi->threshold,
                                    ctx.pc.semi->refurbish, ctx.root / "pseudo", ctx.process);
    }
    r.summary["semi_pseudo_labels"] = r.result;
    return r;
  }

 private:
  static std::vector<std::filesystem::path> inputs_of(const RunContext& ctx) {
    return {ctx.root / "moe" / "expert.pt", ctx.root / "select" / "clean_indices.npy"};
  }
};

// The Trainer's setup of a semi-<modality> stage: ce on the clean set's given labels and the
// pseudo-labelled rejected samples; the hold-out drawn by and scored on the run's labels.
TrainSetup semi_setup(const TrainConfig& c, const RunContext& ctx) {
  const auto given = training_labels(*ctx.ds, ctx.labels);
  const auto path = pseudo_file(ctx);
  const auto pseudo = npy::load<std::int64_t>(path);
  NE_CHECK(pseudo.size() == given.size(), DataError, "{}: {} rows for a training split of {}", path.string(),
           pseudo.size(), given.size());
  const auto C = ctx.ds->meta().num_classes;
  for (auto v : pseudo)
    NE_CHECK(v == kNoPseudoLabel || (v >= 0 && v < C), DataError, "{}: label {} outside [0, {})", path.string(), v, C);
  auto t = pseudo_training(pseudo, given);
  NE_LOG_INFO("[run] stage {}: {} of {} training samples (clean + pseudo-labelled), the hold-out on the run's labels",
              c.name, t.positions.size(), given.size());
  TrainSetup s;
  s.factory = make_method;
  s.subset = std::move(t.positions);
  s.train_labels = std::move(t.labels);
  s.split_labels = given;
  return s;
}

}  // namespace

TrainSetup validated_on_run_labels(const TrainConfig&, const RunContext& ctx) {
  TrainSetup s;
  s.factory = make_method;
  s.split_labels = training_labels(*ctx.ds, ctx.labels);
  return s;
}

void add_semi_stages(StageGraph& g, const RunContext& ctx, const TrainConfig& ce) {
  g.add(std::make_unique<PseudoNode>());
  std::vector<std::string> semi;
  for (const auto m : ctx.pc.modalities) {
    const std::string name = std::string("semi-") + data::modality_name(m);
    TrainConfig c = ce;
    c.name = name;
    c.modality = m;
    c.merge_json(ctx.pc.semi->train, ctx.what + ": semi.train");
    TrainNodeSpec spec;
    spec.node = name;
    spec.method = "semi";
    spec.candidate = false;  // one modality: the round's answer is moe-semi
    spec.inputs = {"pseudo"};
    spec.input_files = {pseudo_file(ctx)};
    if (ctx.pc.pretrain) {
      c.init_from = pretrained_encoder(ctx, m).string();
      spec.inputs.push_back(std::string("pretrain-") + data::modality_name(m));
      spec.input_files.push_back(c.init_from);
    }
    spec.setup = semi_setup;
    g.add(make_train_node(c, std::move(spec)));
    semi.push_back(name);
  }
  const auto section = ctx.pc.semi_moe_section(ctx.what);
  g.add(make_moe_node(ctx, semi, "moe-semi", "noiseerasar+semi", &section));
}

}  // namespace ne::train
