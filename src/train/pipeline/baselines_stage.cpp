#include <torch/torch.h>

#include "train/baselines_stage.h"

#include <chrono>

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"
#include "train/loop.h"
#include "train/npc_run.h"

namespace ne::train {
namespace {

nlohmann::json row(const std::string& method, const nlohmann::json& eval, const std::string& selected) {
  return {{"method", method}, {"modality", "joint"}, {"top1", eval.at("top1")}, {"top5", eval.at("top5")},
          {"selected", selected}};
}

nlohmann::json sop_stage(const nlohmann::json& sec, const TrainConfig& base, bool fresh, const std::string& what) {
  TrainConfig c = base;
  c.name = "sop-joint";
  c.method.name = "sop";
  c.modality = "joint";
  if (sec.contains("sop")) c.merge_json(sec["sop"], what + ": baselines.sop");
  const auto dir = std::filesystem::path(c.out) / c.name;
  const bool same = std::filesystem::exists(dir / "config.json") && json::read_file(dir / "config.json") == c.to_json();
  if (!fresh && same && std::filesystem::exists(dir / "result.json") && std::filesystem::exists(dir / "expert.pt")) {
    NE_LOG_INFO("[run] stage {}: done already, skipped", c.name);
    return json::read_file(dir / "result.json");
  }
  RunOptions ro;
  ro.resume = !fresh && same && std::filesystem::exists(dir / "state.pt");
  ro.overwrite = !ro.resume;
  NE_LOG_INFO("[run] stage {}: {}", c.name, ro.resume ? "resuming" : "starting");
  const auto t0 = std::chrono::steady_clock::now();
  auto out = run_training(c, ro);
  NE_CHECK(!out.interrupted, Error, "interrupted during stage {}: rerun the same command to continue", c.name);
  out.result["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  json::write_file(dir / "result.json", out.result);
  return out.result;
}

nlohmann::json npc_stage(const nlohmann::json& sec, const TrainConfig& base, const std::filesystem::path& ce_expert,
                         bool fresh, const std::string& what) {
  NpcConfig c;
  c.ckpt = ce_expert.string();
  c.base = base;
  c.base.modality = "joint";
  c.out = std::filesystem::path(base.out) / "npc-joint";
  if (sec.contains("npc")) {
    const auto& n = sec["npc"];
    json::check_keys(n, {"epochs", "min_steps", "lr", "prior_norm", "beta", "knn", "batch_size"}, what + ": baselines.npc");
    c.epochs = n.value("epochs", c.epochs);
    c.lr = n.value("lr", c.lr);
    c.min_steps = n.value("min_steps", c.min_steps);
    c.prior_norm = n.value("prior_norm", c.prior_norm);
    c.beta = n.value("beta", c.beta);
    c.knn = n.value("knn", c.knn);
    if (n.contains("batch_size")) c.base.batch_size = c.base.test_batch_size = n["batch_size"].get<int>();
  }
  const bool same = std::filesystem::exists(c.out / "npc_config.json") &&
                    json::read_file(c.out / "npc_config.json") == c.to_json();
  if (!fresh && same && std::filesystem::exists(c.out / "result.json") &&
      std::filesystem::last_write_time(c.out / "result.json") >= std::filesystem::last_write_time(ce_expert)) {
    NE_LOG_INFO("[run] stage npc-joint: done already, skipped");
    return json::read_file(c.out / "result.json");
  }
  NE_LOG_INFO("[run] stage npc-joint: starting (on {})", c.ckpt);
  return run_npc(c);
}

}  // namespace

nlohmann::json run_baselines_stage(const nlohmann::json& sec, const TrainConfig& base,
                                   const std::filesystem::path& ce_expert, bool fresh, const std::string& what) {
  json::check_keys(sec, {"methods", "sop", "npc"}, what + ": baselines");
  const auto methods = sec.value("methods", std::vector<std::string>{"sop", "npc"});
  auto rows = nlohmann::json::array();
  for (const auto& m : methods) {
    if (m == "sop") {
      auto r = sop_stage(sec, base, fresh, what);
      rows.push_back(row("sop", r["best_val"], "best-val"));
      rows.back()["wall_s"] = r.value("wall_s", 0.0);
      rows.push_back(row("sop", r["last"], "last"));
    } else if (m == "npc") {
      auto r = npc_stage(sec, base, ce_expert, fresh, what);
      rows.push_back(row("npc", r["npc"], "ce-joint best-val + npc"));
    } else {
      throw ConfigError(fmt::format("{}: baselines.methods: unknown method '{}' (valid: sop, npc)", what, m));
    }
  }
  return rows;
}

}  // namespace ne::train
