#include <torch/torch.h>

#include "train/pipeline.h"

#include <chrono>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/synth.h"
#include "train/baselines_stage.h"
#include "train/ensemble.h"
#include "train/loop.h"
#include "train/moe_stage.h"
#include "train/noise_labels.h"
#include "train/select.h"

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

// Runs (or skips, or resumes) one training stage.
nlohmann::json train_stage(const TrainConfig& cfg, bool fresh, const std::function<TrainOutcome(const RunOptions&)>& run) {
  const auto dir = std::filesystem::path(cfg.out) / cfg.name;
  const bool same_config = std::filesystem::exists(dir / "config.json") &&
                           json::read_file(dir / "config.json") == cfg.to_json();
  if (!fresh && same_config && std::filesystem::exists(dir / "result.json") && std::filesystem::exists(dir / "expert.pt")) {
    NE_LOG_INFO("[run] stage {}: done already, skipped ({}/result.json)", cfg.name, dir.string());
    return json::read_file(dir / "result.json");
  }
  RunOptions ro;
  ro.resume = !fresh && same_config && std::filesystem::exists(dir / "state.pt");
  ro.overwrite = !ro.resume;
  NE_LOG_INFO("[run] stage {}: {}", cfg.name, ro.resume ? "resuming" : "starting");
  const auto t0 = std::chrono::steady_clock::now();
  auto out = run(ro);
  NE_CHECK(!out.interrupted, Error, "interrupted during stage {}: rerun the same command to continue", cfg.name);
  // this sitting's wall time of the stage (a resumed stage: the time since the resume)
  out.result["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  json::write_file(dir / "result.json", out.result);
  return out.result;
}

nlohmann::json row(const std::string& method, const std::string& modality, const nlohmann::json& eval,
                   const std::string& selected) {
  return {{"method", method}, {"modality", modality}, {"top1", eval.at("top1")}, {"top5", eval.at("top5")},
          {"selected", selected}};
}

// Ensemble weights chosen on the noisy validation split: every co-teaching stage wrote its
// expert's validation logits (val_scores.npy, rows = val_index.npy).
std::vector<double> choose_stream_weights(const std::filesystem::path& root, const std::vector<std::string>& modalities,
                                          const data::Dataset& ds, const std::string& labels,
                                          const std::vector<double>& prior, nlohmann::json& report) {
  std::vector<torch::Tensor> val;
  std::vector<std::int64_t> index;
  for (const auto& m : modalities) {
    const auto dir = root / ("coteach-" + m);
    NE_CHECK(std::filesystem::exists(dir / "val_scores.npy"), ConfigError,
             "ensemble.choose = val needs {}/val_scores.npy (a validation split: train.val_fraction > 0)", dir.string());
    auto idx = npy::load<std::int64_t>(dir / "val_index.npy");
    NE_CHECK(index.empty() || idx == index, DataError, "{}: validation rows differ from the other streams'", dir.string());
    index = idx;
    val.push_back(load_scores(dir / "val_scores.npy", static_cast<std::int64_t>(idx.size()), ds.meta().num_classes));
  }
  const auto noisy = labels.empty() ? ds.split("train").labels() : ds.noisy_labels(labels, "train");
  std::vector<std::int64_t> y;
  for (auto i : index) y.push_back(noisy.at(i));
  double acc = 0;
  auto w = choose_ensemble_weights(val, torch::tensor(y, torch::kLong), prior, 10, &acc);
  report["val_samples"] = index.size();
  report["val_acc_noisy"] = acc;
  report["chosen"] = w;
  NE_LOG_INFO("[run] ensemble weights chosen on the noisy validation split ({} samples): {} (val acc {:.3f})",
              index.size(), nlohmann::json(w).dump(), acc);
  return w;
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
  ce.method.name = "ce";
  ce.modality = "joint";
  if (j.contains("baseline")) ce.merge_json(j["baseline"], what + ": baseline");
  auto ce_res = train_stage(ce, po.fresh, [&](const RunOptions& ro) { return run_training(ce, ro); });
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
    ct.method.name = "coteach";
    ct.modality = m;
    if (j.contains("coteach")) ct.merge_json(j["coteach"], what + ": coteach");
    auto res = train_stage(ct, po.fresh, [&](const RunOptions& ro) { return run_training(ct, ro); });
    summary["rows"].push_back(row("coteach", m, res["expert"], res["selected"]));
    summary["wall_s"][ct.name] = res.value("wall_s", 0.0);
    experts.push_back(root / ct.name / "expert.pt");
    const auto& test = ds.split("test");
    stream_scores.push_back(load_scores(root / ct.name / "test_scores.npy", test.size(), ds.meta().num_classes));
  }

  // 4. ensemble of the co-teaching experts (the weights chosen by expert_checkpoint)
  const std::string sel_cfg_expert = base.expert_checkpoint;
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
    sel_report = global_select(sel_cfg, sc);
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
  auto moe_res = train_stage(moe, po.fresh, [&](const RunOptions& ro) { return run_moe(moe, mc, clean, ro); });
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

std::string format_summary_md(const nlohmann::json& s) {
  std::string out = fmt::format("# NoiseEraSAR run: {}\n\nNoise: {} {:.0f}% (labels `{}`); test split, clean labels.\n\n",
                                s["dataset"].get<std::string>(), s["noise"]["type"].get<std::string>(),
                                100 * s["noise"]["ratio"].get<double>(), s["noise"]["labels"].get<std::string>());
  out += "| method | modality | top-1 (%) | top-5 (%) | model selection |\n|---|---|---:|---:|---|\n";
  for (const auto& r : s["rows"])
    out += fmt::format("| {} | {} | {:.2f} | {:.2f} | {} |\n", r["method"].get<std::string>(), r["modality"].get<std::string>(),
                       100 * r["top1"].get<double>(), 100 * r["top5"].get<double>(), r["selected"].get<std::string>());
  if (s.contains("selection"))
    out += fmt::format("\nGlobal selection kept {} samples ({:.1f}% of the training split): precision {:.3f}, recall {:.3f} "
                       "against the true labels.\n",
                       s["selection"]["size"].get<std::int64_t>(), 100 * s["selection"]["fraction"].get<double>(),
                       s["selection"]["precision"].get<double>(), s["selection"]["recall"].get<double>());
  if (s.contains("forget_rate"))
    out += fmt::format("Co-teaching forget rate and selection keep fraction per modality: tau = {:.3f} ({}); keep = {:.3f}.\n",
                       s["forget_rate"]["value"].get<double>(), s["forget_rate"]["source"].get<std::string>(),
                       s["selection"].value("keep_per_modality", 0.0));
  if (s.contains("gate_weights_test"))
    out += fmt::format("Mean CM-MoE gate weights on test: joint {:.3f}, bone {:.3f}, motion {:.3f}.\n",
                       s["gate_weights_test"]["joint"].get<double>(), s["gate_weights_test"]["bone"].get<double>(),
                       s["gate_weights_test"]["motion"].get<double>());
  out += "\n`best-val`: the epoch with the best accuracy on the held-out (noisy) validation split; `last`: the final epoch.\n";
  return out;
}

}  // namespace ne::train
