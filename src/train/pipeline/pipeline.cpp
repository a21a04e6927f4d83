#include <torch/torch.h>

#include "train/pipeline/pipeline.h"

#include <algorithm>
#include <chrono>

#include "dist/world.h"
#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/synth.h"
#include "models/kinds.h"
#include "train/pipeline/baselines_stage.h"
#include "train/pipeline/stage_runner.h"
#include "train/pipeline/ensemble.h"
#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "train/engine/device.h"
#include "train/pipeline/moe_finetuner.h"
#include "train/pipeline/parallel_stages.h"
#include "train/pipeline/noise_labels.h"
#include "train/pipeline/pipeline_config.h"
#include "train/select/selector.h"

namespace ne::train {
namespace {

nlohmann::json row(const std::string& method, const std::string& modality, const nlohmann::json& eval,
                   const std::string& selected) {
  return {{"method", method}, {"modality", modality}, {"top1", eval.at("top1")}, {"top5", eval.at("top5")},
          {"selected", selected}};
}

nlohmann::json finish(const std::filesystem::path& root, const nlohmann::json& summary) {
  json::write_file(root / "summary.json", summary);
  fs::write_text_atomic(root / "summary.md", format_summary_md(summary));
  NE_LOG_INFO("[run] done: {}/summary.md", root.string());
  return summary;
}

}  // namespace

nlohmann::json run_pipeline(const PipelineOptions& po) {
  const std::string what = po.config.string();
  auto pc = PipelineConfig::from_json(json::read_file(po.config), what);
  std::string name = pc.name;
  if (po.seed > 0) {
    // one seed of a config: the noise draw and every initialisation/augmentation follow it
    if (pc.noise) pc.noise->seed = po.seed;
    pc.train["seed"] = po.seed;
    const auto cut = name.rfind("-seed");
    if (cut != std::string::npos && cut + 5 < name.size() &&
        name.find_first_not_of("0123456789", cut + 5) == std::string::npos)
      name.resize(cut);
    name += fmt::format("-seed{}", po.seed);
  }
  const std::filesystem::path root = std::filesystem::path(po.out_override.empty() ? pc.out : po.out_override) / name;
  fs::ensure_dir(root);
  NE_LOG_INFO("[run] pipeline {} -> {}", name, root.string());

  // 1. dataset
  const std::string dataset = pc.dataset;
  if (!std::filesystem::exists(std::filesystem::path(dataset) / "meta.json")) {
    NE_CHECK(pc.synth.has_value(), DataError, "{}: dataset {} does not exist (add a \"synth\" section to generate one)",
             what, dataset);
    NE_LOG_INFO("[run] generating the synthetic dataset in {}", dataset);
    data::write_synth_dataset(*pc.synth, dataset);
  }
  dist::barrier();  // multi-process jobs: rank 0 wrote it (the others' writes are suppressed)
  data::Dataset ds(dataset);

  // 2. noise
  noise::NoiseOptions no;
  std::string labels;
  if (pc.noise) {
    no = *pc.noise;
    labels = ensure_noisy_labels(ds, no);
  }
  dist::barrier();

  // 3. stage configs: base <- train <- per-stage overrides
  TrainConfig base;
  base.dataset = dataset;
  base.labels = labels;
  base.out = root.string();
  base.merge_json(pc.train, what + ": train");
  if (po.parallel_nets) base.parallel_nets = *po.parallel_nets;
  std::vector<std::string> modalities;  // the stage names' modality part
  for (auto m : pc.modalities) modalities.emplace_back(data::modality_name(m));
  nlohmann::json summary = {{"dataset", ds.meta().name}, {"dataset_dir", dataset},
                            {"noise", {{"type", noise::noise_type_name(no.type)}, {"ratio", labels.empty() ? 0.0 : no.ratio},
                                       {"labels", labels}}},
                            {"rows", nlohmann::json::array()}};

  summary["wall_s"] = nlohmann::json::object();
  summary["coords"] = {{"dataset", ds.meta().name}, {"backbone", models::backbone_name(base.model.backbone)},
                       {"seed", base.seed}, {"noise_type", summary["noise"]["type"]}, {"ratio", summary["noise"]["ratio"]},
                       {"methods", nlohmann::json::array()}};
  // the groups asked for (a ce stage that runs only because NPC needs it is not among them)
  for (auto m : {RunMethod::ce, RunMethod::sop, RunMethod::npc, RunMethod::noiseerasar})
    if (pc.methods.empty() ? pc.runs(m) : std::find(pc.methods.begin(), pc.methods.end(), m) != pc.methods.end())
      summary["coords"]["methods"].push_back(m);

  BaselinesSection bl = pc.baselines.value_or(BaselinesSection{});
  bl.methods = pc.baseline_methods();
  const bool npc = std::find(bl.methods.begin(), bl.methods.end(), BaselineKind::npc) != bl.methods.end();
  // --jobs: the training stages that need nothing but the labels run at once in child processes
  // (NPC calibrates the ce expert, so the baselines wait for it when NPC is among them)
  std::vector<std::string> in_children;  // stages already run (fresh if asked) by --jobs children
  if (po.only_stage.empty() && po.jobs > 1 && !dist::active()) {
    std::vector<std::string> independent;
    if (pc.runs(RunMethod::ce)) independent.push_back("ce-joint");
    if (!bl.methods.empty() && !npc) independent.push_back("baselines");
    if (pc.runs(RunMethod::noiseerasar))
      for (const auto& m : modalities) independent.push_back("coteach-" + m);
    if (independent.size() > 1) {
      run_stages_in_parallel(po, root, independent, std::min<int>(po.jobs, independent.size()),
                             std::max(1, po.threads / std::min<int>(po.jobs, independent.size())));
      in_children = independent;  // the pass below finds them done
    }
  }
  auto fresh_for = [&](const std::string& stage) {
    return po.fresh && std::find(in_children.begin(), in_children.end(), stage) == in_children.end();
  };
  auto want = [&](const std::string& stage) { return po.only_stage.empty() || po.only_stage == stage; };
  auto only_done = [&](const nlohmann::json& res) {
    return nlohmann::json{{"only_stage", po.only_stage}, {"result", res}};
  };

  TrainConfig ce = base;
  ce.name = "ce-joint";
  ce.method.name = MethodKind::ce;
  ce.modality = data::Modality::joint;
  ce.merge_json(pc.baseline, what + ": baseline");
  if (pc.runs(RunMethod::ce) && want(ce.name)) {
    auto ce_res = run_train_stage(ce, fresh_for(ce.name), [&](const RunOptions& ro) { return run_training(ce, ro); });
    if (!po.only_stage.empty()) return only_done(ce_res);
    summary["wall_s"][ce.name] = ce_res.value("wall_s", 0.0);
    summary["rows"].push_back(row("ce", "joint", ce_res["best_val"], "best-val"));
    summary["rows"].push_back(row("ce", "joint", ce_res["last"], "last"));
  }
  if (!bl.methods.empty() && want("baselines")) {  // SOP / NPC (issue 6), see baselines_stage.h
    auto rows = run_baselines_stage(bl, base, root / ce.name / "expert.pt", fresh_for("baselines"), what);
    if (!po.only_stage.empty()) return only_done(rows);
    for (auto& r : rows) {
      if (r.contains("wall_s")) summary["wall_s"][r["method"].get<std::string>() + "-joint"] = r["wall_s"];
      r.erase("wall_s");
      summary["rows"].push_back(r);
    }
  }
  if (!pc.runs(RunMethod::noiseerasar)) {
    NE_CHECK(po.only_stage.empty(), ConfigError, "--only-stage {}: {} runs no such stage", po.only_stage, what);
    return finish(root, summary);
  }

  std::vector<std::filesystem::path> experts;
  std::vector<torch::Tensor> stream_scores;
  std::vector<double> noise_estimates;  // per co-teaching stage with method.forget_rate "auto"
  for (std::size_t k = 0; k < modalities.size(); ++k) {
    const auto& m = modalities[k];
    TrainConfig ct = base;
    ct.name = "coteach-" + m;
    ct.method.name = MethodKind::coteach;
    ct.modality = pc.modalities[k];
    ct.merge_json(pc.coteach, what + ": coteach");
    if (!want(ct.name)) continue;
    auto res = run_train_stage(ct, fresh_for(ct.name), [&](const RunOptions& ro) { return run_training(ct, ro); });
    if (!po.only_stage.empty()) return only_done(res);
    summary["rows"].push_back(row("coteach", m, res["expert"], res["selected"]));
    summary["wall_s"][ct.name] = res.value("wall_s", 0.0);
    experts.push_back(root / ct.name / "expert.pt");
    if (res.contains("noise_rate_estimate")) noise_estimates.push_back(res["noise_rate_estimate"]["value"].get<double>());
    const auto& test = ds.split("test");
    stream_scores.push_back(load_scores(root / ct.name / "test_scores.npy", test.size(), ds.meta().num_classes));
  }

  NE_CHECK(po.only_stage.empty(), ConfigError, "--only-stage {}: {} runs no such training stage (ce-joint, baselines, "
           "coteach-<modality>)", po.only_stage, what);

  // 4. ensemble of the co-teaching experts (the weights chosen by expert_checkpoint)
  const std::string sel_cfg_expert = to_string(base.expert_checkpoint);
  const std::vector<double>& weights = pc.ensemble.weights;
  nlohmann::json ensemble_choice = {{"choose", pc.ensemble.choose}, {"prior", weights}};
  std::vector<std::pair<std::string, std::vector<double>>> ensembles = {{"ensemble", weights}};
  if (pc.ensemble.choose == EnsembleChoice::val)  // the fixed-weight row stays (the paper's ablation); the chosen weights add a row
    ensembles.push_back({"ensemble-val", choose_stream_weights(root, modalities, ds, labels, weights, ensemble_choice)});
  for (const auto& [method_name, w] : ensembles) {
    auto fused = ensemble_scores(stream_scores, w);
    const auto& test = ds.split("test");
    auto r = score_tensor_metrics(fused, torch::tensor(test.labels(), torch::kLong), ds.meta().num_classes);
    write_scores(root / (method_name == "ensemble" ? "ensemble_scores.npy" : "ensemble_val_scores.npy"), fused);
    std::string mods;
    for (auto& m : modalities) mods += (mods.empty() ? "" : "+") + m;
    auto rr = row(method_name, mods, r.to_json(), sel_cfg_expert);
    rr["weights"] = w;
    if (method_name != "ensemble") rr["weights_choice"] = ensemble_choice;
    summary["rows"].push_back(rr);
  }

  // 5. global selection
  SelectConfig sc;
  sc.modalities = pc.modalities;
  sc.experts = experts;
  sc.out_dir = root / "select";
  TrainConfig sel_cfg = base;
  sel_cfg.merge_json(pc.coteach, what + ": coteach");
  // tau and the keep fraction come from the same source: the given forget rate, the experts'
  // estimates (auto) or the label file's true ratio; select.keep overrides the keep fraction
  nlohmann::json forget_rate;
  {
    const auto& fr = sel_cfg.method.forget_rate;
    double mean_estimate = 0;
    for (double e : noise_estimates) mean_estimate += e / noise_estimates.size();
    if (fr.is_given())
      forget_rate = {{"value", fr.value}, {"source", "method.forget_rate"}};
    else if (fr.is_auto())
      forget_rate = {{"value", mean_estimate},
                     {"source", "estimated from the training losses after the warm-up (auto; mean of the experts' estimates)"},
                     {"per_modality", noise_estimates}};
    else
      forget_rate = {{"value", label_noise_ratio(ds, labels)},
                     {"source", "the label file's true noise ratio (as the official code)"}};
  }
  sc.keep = pc.select.keep >= 0 ? pc.select.keep : 1.0 - forget_rate["value"].get<double>();
  sc.per_class = pc.select.per_class;
  nlohmann::json sel_report;
  if (!po.fresh && selection_is_current(sc, &sel_report)) {
    NE_LOG_INFO("[run] stage select: done already, skipped");
  } else {
    const auto t0 = std::chrono::steady_clock::now();
    sel_report = Selector(sel_cfg, sc).run();
    sel_report["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    json::write_file(sc.out_dir / "select_report.json", sel_report);
  }
  summary["wall_s"]["select"] = sel_report.value("wall_s", 0.0);
  summary["selection"] = sel_report["union"];
  summary["selection"]["keep_per_modality"] = sel_report["keep"];
  summary["selection"]["per_class"] = sel_report.value("per_class", false);
  summary["forget_rate"] = forget_rate;
  auto clean = npy::load<std::int64_t>(sc.out_dir / "clean_indices.npy");

  // 6. CM-MoE
  TrainConfig moe = moe_defaults(base);
  moe.name = "moe";
  MoeConfig mc = pc.moe.options;
  mc.joint = experts[0];
  mc.bone = experts[1];
  mc.motion = experts[2];
  moe.merge_json(pc.moe.train, what + ": moe.train");
  // the stage is the same when its training config and MoE options are (a changed
  // moe.unfreeze_experts, fuse or gate reruns it) and no expert or clean set is newer than it
  Stage moe_stage;
  moe_stage.name = moe.name;
  moe_stage.dir = root / moe.name;
  moe_stage.identity = moe_identity(moe, mc);
  moe_stage.identity_file = "moe_config.json";
  moe_stage.complete = complete_moe_identity;
  moe_stage.inputs = experts;
  moe_stage.inputs.push_back(sc.out_dir / "clean_indices.npy");
  auto moe_res = run_stage(moe_stage, po.fresh, [&](const RunOptions& ro) { return MoeFineTuner(moe, mc, clean).run(ro); });
  summary["wall_s"]["moe"] = moe_res.value("wall_s", 0.0);
  summary["rows"].push_back(row("noiseerasar", "joint+bone+motion", moe_res["best_val"], "best-val"));
  summary["rows"].push_back(row("noiseerasar", "joint+bone+motion", moe_res["last"], "last"));
  summary["noiseerasar_selected"] = moe_res["selected"];
  summary["gate_weights_test"] = {{"joint", moe_res["gate_weights_test"]["joint"]},
                                  {"bone", moe_res["gate_weights_test"]["bone"]},
                                  {"motion", moe_res["gate_weights_test"]["motion"]}};

  return finish(root, summary);
}

}  // namespace ne::train
