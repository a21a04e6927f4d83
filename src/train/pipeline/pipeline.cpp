#include <torch/torch.h>

#include "train/pipeline/pipeline.h"

#include <chrono>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/synth.h"
#include "train/pipeline/baselines_stage.h"
#include "train/pipeline/stage_runner.h"
#include "train/pipeline/ensemble.h"
#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "train/engine/device.h"
#include "train/pipeline/moe_finetuner.h"
#include "train/pipeline/noise_labels.h"
#include "train/select/selector.h"

namespace ne::train {
namespace {

data::SynthOptions synth_options(const nlohmann::json& j) {
  data::SynthOptions o;
  json::check_keys(j, {"seed", "classes", "subjects", "views", "reps", "frames", "min_length", "max_length", "jitter",
                       "drop_prob", "distractor_prob", "fidget", "benchmark", "persons"},
                   "run config: synth");
  o.seed = j.value("seed", o.seed);
  o.classes = j.value("classes", o.classes);
  o.subjects = j.value("subjects", o.subjects);
  o.views = j.value("views", o.views);
  o.reps = j.value("reps", o.reps);
  o.max_frames = j.value("frames", o.max_frames);
  o.min_length = j.value("min_length", o.min_length);
  o.max_length = j.value("max_length", std::min(o.max_length, o.max_frames));
  o.jitter = j.value("jitter", o.jitter);
  o.drop_prob = j.value("drop_prob", o.drop_prob);
  o.distractor_prob = j.value("distractor_prob", o.distractor_prob);
  o.fidget = j.value("fidget", o.fidget);
  o.benchmark = j.value("benchmark", o.benchmark);
  o.persons = j.value("persons", o.persons);
  return o;
}

nlohmann::json row(const std::string& method, const std::string& modality, const nlohmann::json& eval,
                   const std::string& selected) {
  return {{"method", method}, {"modality", modality}, {"top1", eval.at("top1")}, {"top5", eval.at("top5")},
          {"selected", selected}};
}

}  // namespace

nlohmann::json run_pipeline(const PipelineOptions& po) {
  auto j = json::read_file(po.config);
  const std::string what = po.config.string();
  json::check_keys(j, {"name", "out", "dataset", "synth", "noise", "train", "baseline", "baselines", "coteach", "modalities", "select",
                       "moe", "ensemble", "description"},
                   what);
  std::string name = j.value("name", "run");
  if (po.seed > 0) {
    // one seed of a config: the noise draw and every initialisation/augmentation follow it
    if (j.contains("noise")) j["noise"]["seed"] = po.seed;
    j["train"]["seed"] = po.seed;
    const auto cut = name.rfind("-seed");
    if (cut != std::string::npos && cut + 5 < name.size() &&
        name.find_first_not_of("0123456789", cut + 5) == std::string::npos)
      name.resize(cut);
    name += fmt::format("-seed{}", po.seed);
  }
  const std::filesystem::path root = std::filesystem::path(po.out_override.empty() ? j.value("out", "runs") : po.out_override) / name;
  fs::ensure_dir(root);
  NE_LOG_INFO("[run] pipeline {} -> {}", name, root.string());

  // 1. dataset
  std::string dataset = j.value("dataset", "data/synth");
  if (!std::filesystem::exists(std::filesystem::path(dataset) / "meta.json")) {
    NE_CHECK(j.contains("synth"), DataError, "{}: dataset {} does not exist (add a \"synth\" section to generate one)",
             what, dataset);
    NE_LOG_INFO("[run] generating the synthetic dataset in {}", dataset);
    data::write_synth_dataset(synth_options(j["synth"]), dataset);
  }
  data::Dataset ds(dataset);

  // 2. noise
  noise::NoiseOptions no;
  std::string labels;
  if (j.contains("noise")) {
    const auto& n = j["noise"];
    json::check_keys(n, {"type", "ratio", "seed", "variant", "partner_prob"}, what + ": noise");
    no.type = noise::parse_noise_type(n.value("type", "symmetric"));
    no.ratio = n.value("ratio", 0.5);
    no.seed = n.value("seed", 1ULL);
    no.variant = n.value("variant", "exact");
    no.partner_prob = n.value("partner_prob", 0.6);
    labels = ensure_noisy_labels(ds, no);
  }

  // 3. stage configs: base <- train <- per-stage overrides
  TrainConfig base;
  base.dataset = dataset;
  base.labels = labels;
  base.out = root.string();
  if (j.contains("train")) base.merge_json(j["train"], what + ": train");
  const std::vector<std::string> modalities = j.value("modalities", std::vector<std::string>{"joint", "bone", "motion"});
  nlohmann::json summary = {{"dataset", ds.meta().name}, {"dataset_dir", dataset},
                            {"noise", {{"type", noise::noise_type_name(no.type)}, {"ratio", labels.empty() ? 0.0 : no.ratio},
                                       {"labels", labels}}},
                            {"rows", nlohmann::json::array()}};

  TrainConfig ce = base;
  ce.name = "ce-joint";
  ce.method.name = MethodKind::ce;
  ce.modality = "joint";
  if (j.contains("baseline")) ce.merge_json(j["baseline"], what + ": baseline");
  auto ce_res = run_train_stage(ce, po.fresh, [&](const RunOptions& ro) { return run_training(ce, ro); });
  summary["wall_s"] = nlohmann::json::object();
  summary["wall_s"][ce.name] = ce_res.value("wall_s", 0.0);
  summary["rows"].push_back(row("ce", "joint", ce_res["best_val"], "best-val"));
  summary["rows"].push_back(row("ce", "joint", ce_res["last"], "last"));
  if (j.contains("baselines"))  // SOP / NPC (issue 6), see baselines_stage.h
    for (auto& r : run_baselines_stage(j["baselines"], base, root / ce.name / "expert.pt", po.fresh, what)) {
      if (r.contains("wall_s")) summary["wall_s"][r["method"].get<std::string>() + "-joint"] = r["wall_s"];
      r.erase("wall_s");
      summary["rows"].push_back(r);
    }

  std::vector<std::filesystem::path> experts;
  std::vector<torch::Tensor> stream_scores;
  for (const auto& m : modalities) {
    TrainConfig ct = base;
    ct.name = "coteach-" + m;
    ct.method.name = MethodKind::coteach;
    ct.modality = m;
    if (j.contains("coteach")) ct.merge_json(j["coteach"], what + ": coteach");
    auto res = run_train_stage(ct, po.fresh, [&](const RunOptions& ro) { return run_training(ct, ro); });
    summary["rows"].push_back(row("coteach", m, res["expert"], res["selected"]));
    summary["wall_s"][ct.name] = res.value("wall_s", 0.0);
    experts.push_back(root / ct.name / "expert.pt");
    const auto& test = ds.split("test");
    stream_scores.push_back(load_scores(root / ct.name / "test_scores.npy", test.size(), ds.meta().num_classes));
  }

  // 4. ensemble of the co-teaching experts (the weights chosen by expert_checkpoint)
  const std::string sel_cfg_expert = to_string(base.expert_checkpoint);
  std::vector<double> weights = {0.6, 0.6, 0.4};
  std::string choose = "fixed";
  if (j.contains("ensemble")) {
    json::check_keys(j["ensemble"], {"weights", "choose"}, what + ": ensemble");
    weights = j["ensemble"].value("weights", weights);
    choose = j["ensemble"].value("choose", choose);
    NE_CHECK(choose == "fixed" || choose == "val", ConfigError, "{}: ensemble.choose must be fixed or val, got '{}'",
             what, choose);
  }
  weights.resize(modalities.size(), 0.4);
  nlohmann::json ensemble_choice = {{"choose", choose}, {"prior", weights}};
  std::vector<std::pair<std::string, std::vector<double>>> ensembles = {{"ensemble", weights}};
  if (choose == "val")  // the fixed-weight row stays (the paper's ablation); the chosen weights add a row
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
  NE_CHECK(modalities == std::vector<std::string>({"joint", "bone", "motion"}) || !j.contains("moe"), ConfigError,
           "{}: the CM-MoE stage needs modalities [joint, bone, motion]", what);
  SelectConfig sc;
  sc.modalities = modalities;
  sc.experts = experts;
  sc.out_dir = root / "select";
  if (j.contains("select")) sc.keep = j["select"].value("keep", -1.0);
  TrainConfig sel_cfg = base;
  if (j.contains("coteach")) sel_cfg.merge_json(j["coteach"], what + ": coteach");
  nlohmann::json sel_report;
  if (!po.fresh && std::filesystem::exists(sc.out_dir / "select_report.json") &&
      std::filesystem::exists(sc.out_dir / "clean_indices.npy") &&
      std::filesystem::last_write_time(sc.out_dir / "clean_indices.npy") >= std::filesystem::last_write_time(experts.back())) {
    NE_LOG_INFO("[run] stage select: done already, skipped");
    sel_report = json::read_file(sc.out_dir / "select_report.json");
  } else {
    const auto t0 = std::chrono::steady_clock::now();
    sel_report = Selector(sel_cfg, sc).run();
    sel_report["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    json::write_file(sc.out_dir / "select_report.json", sel_report);
  }
  summary["wall_s"]["select"] = sel_report.value("wall_s", 0.0);
  summary["selection"] = sel_report["union"];
  summary["selection"]["keep_per_modality"] = sel_report["keep"];
  {
    const bool given = sel_cfg.method.forget_rate >= 0;
    summary["forget_rate"] = {{"value", given ? sel_cfg.method.forget_rate : label_noise_ratio(ds, labels)},
                              {"source", given ? "method.forget_rate" : "the label file's true noise ratio (as the official code)"}};
  }
  auto clean = npy::load<std::int64_t>(sc.out_dir / "clean_indices.npy");

  // 6. CM-MoE
  TrainConfig moe = moe_defaults(base);
  moe.name = "moe";
  MoeConfig mc;
  mc.joint = experts[0];
  mc.bone = experts[1];
  mc.motion = experts[2];
  if (j.contains("moe")) {
    const auto& m = j["moe"];
    json::check_keys(m, {"train", "unfreeze_experts", "cache_experts", "fuse", "gate_base_channels", "gate_dropout"},
                     what + ": moe");
    if (m.contains("train")) moe.merge_json(m["train"], what + ": moe.train");
    mc.unfreeze_experts = m.value("unfreeze_experts", false);
    mc.cache_experts = m.value("cache_experts", false);
    mc.fuse = m.value("fuse", "logits");
    mc.gate_base_channels = m.value("gate_base_channels", 64);
    mc.gate_dropout = m.value("gate_dropout", 0.1);
  }
  auto moe_res = run_train_stage(moe, po.fresh, [&](const RunOptions& ro) { return MoeFineTuner(moe, mc, clean).run(ro); });
  summary["wall_s"]["moe"] = moe_res.value("wall_s", 0.0);
  summary["rows"].push_back(row("noiseerasar", "joint+bone+motion", moe_res["best_val"], "best-val"));
  summary["rows"].push_back(row("noiseerasar", "joint+bone+motion", moe_res["last"], "last"));
  summary["noiseerasar_selected"] = moe_res["selected"];
  summary["gate_weights_test"] = {{"joint", moe_res["gate_weights_test"]["joint"]},
                                  {"bone", moe_res["gate_weights_test"]["bone"]},
                                  {"motion", moe_res["gate_weights_test"]["motion"]}};

  json::write_file(root / "summary.json", summary);
  fs::write_text_atomic(root / "summary.md", format_summary_md(summary));
  NE_LOG_INFO("[run] done: {}/summary.md", root.string());
  return summary;
}

}  // namespace ne::train
