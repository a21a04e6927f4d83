// The global selection over the co-teaching experts (select/selector.h). Its keep fraction
// follows co-teaching's forget rate: the given one, the experts' estimates (auto) or the label
// file's true ratio; select.keep overrides it. A selection made by the same experts (none newer),
// keep and rule is reused.
#include <torch/torch.h>

#include <algorithm>
#include <chrono>

#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "train/engine/loaders.h"
#include "train/pipeline/stage_nodes.h"
#include "train/select/selector.h"

namespace ne::train {
namespace {

class SelectNode : public StageNode {
 public:
  explicit SelectNode(std::vector<std::string> in) : StageNode("select", std::move(in), false) {}

  StageStatus status(const RunContext& ctx) const override {
    std::vector<double> estimates;
    for (const auto& name : inputs()) {
      if (name.rfind("coteach-", 0) != 0) continue;
      const auto p = ctx.root / name / "result.json";
      if (!std::filesystem::exists(p)) return {StageStatus::start, "after its inputs"};
      const auto j = json::read_file(p);
      if (j.contains("noise_rate_estimate")) estimates.push_back(j["noise_rate_estimate"]["value"].get<double>());
    }
    if (ctx.fresh_for(name())) return {StageStatus::start, "--fresh"};
    if (selection_is_current(select_config(ctx, estimates, nullptr))) return {StageStatus::done, ""};
    return {StageStatus::start, "no current selection (experts newer, or keep / rule changed)"};
  }

  StageResult run(RunContext& ctx, const StageResults& in) override {
    std::vector<double> estimates;
    for (const auto& name : inputs())
      if (name.rfind("coteach-", 0) == 0 && in.at(name).noise_rate_estimate) estimates.push_back(*in.at(name).noise_rate_estimate);
    nlohmann::json forget_rate;
    const auto sc = select_config(ctx, estimates, &forget_rate);
    nlohmann::json report;
    if (!ctx.fresh_for(name()) && selection_is_current(sc, &report)) {
      NE_LOG_INFO("[run] stage select: done already, skipped");
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      report = Selector(coteach_config(ctx), sc, ctx.process).run();
      report["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (ctx.process.writes()) json::write_file(sc.out_dir / "select_report.json", report);
    }
    StageResult r;
    r.result = report;
    r.wall_s["select"] = report.value("wall_s", 0.0);
    r.summary["selection"] = report.contains("clean") ? report["clean"] : report["union"];  // (older reports: the union)
    r.summary["selection"]["min_votes"] = report.value("min_votes", 1);
    r.summary["selection"]["keep_per_modality"] = report["keep"];
    r.summary["selection"]["per_class"] = report.value("per_class", false);
    r.summary["forget_rate"] = forget_rate;
    r.clean = npy::load<std::int64_t>(sc.out_dir / "clean_indices.npy");
    return r;
  }

 private:
  static TrainConfig coteach_config(const RunContext& ctx) {
    TrainConfig c = ctx.base;
    c.merge_json(ctx.pc.coteach, ctx.what + ": coteach");
    return c;
  }
  // The selection's config; *forget_rate (when given) gets the forget rate and its source.
  SelectConfig select_config(const RunContext& ctx, const std::vector<double>& estimates, nlohmann::json* forget_rate) const {
    const auto fr = coteach_config(ctx).method.forget_rate;
    double mean = 0;
    for (double e : estimates) mean += e / estimates.size();
    nlohmann::json f;
    const bool from_knn = forget_rate_from_knn(ctx, fr);
    if (from_knn)
      f = {{"value", knn_forget_rate(ctx).value_or(0.0)},
           {"source", "the kNN noise-rate estimate in the pretrained embeddings (pretrain.forget_rate_from_knn)"}};
    else if (fr.is_given())
      f = {{"value", fr.value}, {"source", "method.forget_rate"}};
    else if (fr.is_auto())
      f = {{"value", mean},
           {"source", "estimated from the training losses after the warm-up (auto; mean of the experts' estimates)"},
           {"per_modality", estimates}};
    else
      f = {{"value", label_noise_ratio(*ctx.ds, ctx.labels)}, {"source", "the label file's true noise ratio (as the official code)"}};
    SelectConfig sc;
    std::size_t stream = 0;  // the co-teaching inputs come in the run's modality order
    for (const auto& name : inputs()) {
      if (name.rfind("coteach-", 0) != 0) continue;
      const auto m = ctx.pc.modalities.at(stream++);
      SelectExpert e{ctx.root / name / "expert.pt", {}};
      if (ctx.pc.select.criterion != SelectCriterion::loss) e.knn_agreement = knn_agreement_file(ctx, m);
      sc.experts.set(m, e);
    }
    sc.out_dir = ctx.root / "select";
    sc.keep = ctx.pc.select.keep >= 0 ? ctx.pc.select.keep : 1.0 - f["value"].get<double>();
    sc.per_class = ctx.pc.select.per_class;
    sc.criterion = ctx.pc.select.criterion;
    sc.min_votes = ctx.pc.select.min_votes;
    if (forget_rate) *forget_rate = f;
    return sc;
  }
};

}  // namespace

std::unique_ptr<StageNode> make_select_node(std::vector<std::string> coteach_nodes) {
  return std::make_unique<SelectNode>(std::move(coteach_nodes));
}

}  // namespace ne::train
