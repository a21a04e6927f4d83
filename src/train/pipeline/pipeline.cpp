#include <torch/torch.h>

#include "train/pipeline/pipeline.h"

#include <algorithm>
#include <cmath>

#include <fmt/ranges.h>

#include "common/child_process.h"
#include "common/config_extends.h"
#include "common/config_root.h"
#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/synth.h"
#include "models/kinds.h"
#include "train/pipeline/branch_run.h"
#include "train/pipeline/noise_labels.h"
#include "train/pipeline/stage_nodes.h"
#include "train/pipeline/verdict.h"

namespace ne::train {
namespace {

// "<name>-seedS" for --seed S (a trailing "-seedN" of the config's name is replaced)
std::string seeded_name(std::string name, std::uint64_t seed) {
  const auto cut = name.rfind("-seed");
  if (cut != std::string::npos && cut + 5 < name.size() &&
      name.find_first_not_of("0123456789", cut + 5) == std::string::npos)
    name.resize(cut);
  return name + fmt::format("-seed{}", seed);
}

}  // namespace

Pipeline::Pipeline(PipelineOptions po) : po_(std::move(po)) {
  ctx_.what = po_.config.string();
  ctx_.process = ProcessContext::of_process();
  auto j = read_config(po_.config);  // its "extends" chain applied (common/config_extends.h)
  root_ = ConfigRoot::take(j, po_.config);  // its relative paths resolve against its "root" (docs/configs.md)
  root_.resolve_keys(j, run_config_path_keys());
  ctx_.pc = PipelineConfig::from_json(j, ctx_.what);
  name_ = ctx_.pc.name;
  if (po_.seed > 0) {
    // one seed of a config: the noise draw and every initialisation/augmentation follow it
    if (ctx_.pc.noise) ctx_.pc.noise->seed = po_.seed;
    ctx_.pc.train["seed"] = po_.seed;
    name_ = seeded_name(name_, po_.seed);
  }
  ctx_.root = std::filesystem::path(po_.out_override.empty() ? ctx_.pc.out : po_.out_override) / name_;
  ctx_.fresh = po_.fresh;
}

void Pipeline::prepare(bool write) {
  const auto& pc = ctx_.pc;
  const std::string dataset = pc.dataset;
  if (!std::filesystem::exists(std::filesystem::path(dataset) / "meta.json")) {
    NE_CHECK(pc.synth.has_value(), DataError,
             "{}: dataset {} does not exist (add a \"synth\" section to generate one); {}", ctx_.what, dataset,
             root_.explain(dataset));
    if (!write) {  // --list-stages before the first run: nothing is made, every stage is to run
      if (pc.noise) ctx_.labels = noise_label_name(*pc.noise);
      return set_base();
    }
    if (ctx_.process.writes()) {  // a multi-process job's others wait for it below
      NE_LOG_INFO("[run] generating the synthetic dataset in {}", dataset);
      data::write_synth_dataset(*pc.synth, dataset);
    }
  }
  ctx_.process.parallel->barrier();  // multi-process jobs: rank 0 wrote it
  ctx_.ds = std::make_shared<data::Dataset>(dataset);
  if (pc.noise)
    ctx_.labels = write && ctx_.process.writes() ? ensure_noisy_labels(*ctx_.ds, *pc.noise) : noise_label_name(*pc.noise);
  ctx_.process.parallel->barrier();
  set_base();
}

void Pipeline::set_base() {
  // the stages' base config: the pipeline's, then the train section (each node adds its own)
  const std::string& dataset = ctx_.pc.dataset;
  ctx_.base = TrainConfig{};
  ctx_.base.dataset = dataset;
  ctx_.base.labels = ctx_.labels;
  ctx_.base.out = ctx_.root.string();
  ctx_.base.merge_json(ctx_.pc.train, ctx_.what + ": train");
  if (po_.parallel_nets) ctx_.base.parallel_nets = *po_.parallel_nets;
}

std::string Pipeline::list_stages() {
  prepare(false);
  const std::string unrun =
      ctx_.ds ? "" : fmt::format("not run yet (the first run generates the dataset {})", ctx_.pc.dataset);
  return fmt::format("run {} ({}):\n", ctx_.root.string(), ctx_.what) + build_stage_graph(ctx_).describe(ctx_, unrun);
}

Job Pipeline::child_job(const std::string& stage, int threads) const {
  Job j;
  j.name = stage;
  j.argv = {self_executable().string(), "run", "--config", po_.config.string(), "--only-stage", stage,
            "--threads", std::to_string(threads)};
  if (!po_.out_override.empty()) j.argv.insert(j.argv.end(), {"--out", po_.out_override});
  if (po_.seed > 0) j.argv.insert(j.argv.end(), {"--seed", std::to_string(po_.seed)});
  if (po_.fresh) j.argv.push_back("--fresh");
  // the children already share the cores: a pair's second thread each only on request
  j.argv.insert(j.argv.end(), {"--parallel-nets", po_.parallel_nets == ParallelNets::on ? "on" : "off"});
  j.log = ctx_.root / (stage + ".log");
  return j;
}

nlohmann::json Pipeline::run() {
  fs::ensure_dir(ctx_.root);
  NE_LOG_INFO("[run] pipeline {} -> {}", name_, ctx_.root.string());
  prepare(true);
  auto graph = build_stage_graph(ctx_);
  if (!po_.branch_from.empty() && ctx_.process.writes()) {
    const auto copied = branch_stages(po_.branch_from, ctx_.root, graph.names());
    NE_LOG_INFO("[run] branched from {}: {} stage(s) copied ({}); each is checked like any other, so one whose "
                "configuration or inputs differ here reruns", po_.branch_from.string(), copied.size(),
                fmt::join(copied, ", "));
  }
  ctx_.process.parallel->barrier();
  if (!po_.only_stage.empty())
    return {{"only_stage", po_.only_stage}, {"result", graph.run_one(ctx_, po_.only_stage).result}};
  if (po_.jobs > 1 && !ctx_.process.parallel->multi())
    graph.run_in_children(ctx_, po_.jobs, po_.threads, [&](const std::string& s, int t) { return child_job(s, t); });
  const auto results = graph.run_all(ctx_);
  auto s = summary(graph.names(), results);
  if (ctx_.process.writes()) {
    json::write_file(ctx_.root / "summary.json", s);
    fs::write_text_atomic(ctx_.root / "summary.md", format_summary_md(s));
  }
  NE_LOG_INFO("[run] done: {}/summary.md", ctx_.root.string());
  return s;
}

nlohmann::json Pipeline::summary(const std::vector<std::string>& order, const StageResults& results) const {
  const auto& pc = ctx_.pc;
  const auto& ds = *ctx_.ds;
  const auto noise_type = noise::noise_type_name(pc.noise ? pc.noise->type : noise::NoiseOptions{}.type);
  const double ratio = ctx_.labels.empty() ? 0.0 : pc.noise->ratio;
  nlohmann::json s = {{"dataset", ds.meta().name}, {"dataset_dir", pc.dataset},
                      {"noise", {{"type", noise_type}, {"ratio", ratio}, {"labels", ctx_.labels}}},
                      {"rows", nlohmann::json::array()}, {"wall_s", nlohmann::json::object()}};
  s["coords"] = {{"dataset", ds.meta().name}, {"backbone", models::backbone_name(ctx_.base.model.backbone)},
                 {"seed", ctx_.base.seed}, {"noise_type", noise_type}, {"ratio", ratio},
                 {"methods", nlohmann::json::array()}};
  // the groups asked for (a ce stage that runs only because NPC needs it is not among them)
  for (auto m : {RunMethod::ce, RunMethod::sop, RunMethod::npc, RunMethod::noiseerasar})
    if (pc.methods.empty() ? pc.runs(m) : std::find(pc.methods.begin(), pc.methods.end(), m) != pc.methods.end())
      s["coords"]["methods"].push_back(m);
  // the nodes' contributions in graph order (the rows' order)
  for (const auto& name : order) {
    const auto& r = results.at(name);
    for (const auto& row : r.rows) s["rows"].push_back(row);
    for (const auto& [k, v] : r.wall_s) s["wall_s"][k] = v;
    for (const auto& [k, v] : r.summary.items()) s[k] = v;
  }
  // the validation split's size: a candidate stage's val_index.npy (the split is drawn per label
  // file and seed, the same for every stage), else the configured fraction
  auto n_val = static_cast<std::int64_t>(std::llround(ctx_.base.val_fraction * ds.split("train").size()));
  for (const auto& name : order) {
    const auto it = results.find(name);
    if (it == results.end() || it->second.candidate.empty()) continue;
    const auto idx = it->second.expert.parent_path() / "val_index.npy";
    if (std::filesystem::exists(idx)) {
      n_val = static_cast<std::int64_t>(npy::load<std::int64_t>(idx).size());
      break;
    }
  }
  const auto verdict = pipeline_verdict(order, results, n_val);
  if (!verdict.is_null()) s["verdict"] = verdict;
  return s;
}

}  // namespace ne::train
