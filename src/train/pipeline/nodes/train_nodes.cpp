// The training nodes: ce-joint / sop-joint / their +pretrain rows (one network, rows best-val and
// last), co-teaching per modality (a pair, its expert's row), pretrain-<modality> (no rows) and
// NPC's calibration of the ce-joint expert.
#include <torch/torch.h>

#include <chrono>
#include <thread>

#include "common/error.h"
#include "common/log.h"
#include "train/baselines/npc/npc_run.h"
#include "train/engine/run_lock.h"
#include "train/engine/trainer.h"
#include "train/methods/factory.h"
#include "train/pipeline/stage_nodes.h"

namespace ne::train {

namespace {
// result.json's validation accuracy `key` of the expert's network (nets[expert_net]), if recorded.
std::optional<double> expert_net_val(const nlohmann::json& result, const char* key) {
  if (!result.contains("nets") || !result["nets"].is_array()) return std::nullopt;
  const auto k = result.value("expert_net", 0);
  if (k < 0 || k >= static_cast<int>(result["nets"].size())) return std::nullopt;
  const auto& n = result["nets"][k];
  if (!n.contains(key) || !n[key].is_number()) return std::nullopt;
  return n[key].get<double>();
}
}  // namespace

std::optional<double> chosen_val_acc(const nlohmann::json& result) {
  const bool last = result.value("selected", std::string()) == "last";
  return expert_net_val(result, last ? "final_val" : "best_val");
}

void set_last_epoch(StageResult& r, const nlohmann::json& result, const std::filesystem::path& dir) {
  r.val_acc_last = expert_net_val(result, "final_val");
  if (r.val_acc_last) r.expert_last = dir / fmt::format("net{}_last.pt", result.value("expert_net", 0));
}

namespace {

class TrainNode : public StageNode {
 public:
  TrainNode(TrainConfig cfg, TrainNodeSpec spec)
      : StageNode(spec.node.empty() ? cfg.name : spec.node, spec.inputs, true), cfg_(std::move(cfg)), spec_(std::move(spec)) {}
  StageStatus status(const RunContext& ctx) const override {
    TrainConfig c = cfg_;
    if (spec_.patch && !spec_.patch(c, ctx)) return {StageStatus::start, "after its inputs"};
    for (const auto& f : spec_.input_files)
      if (!std::filesystem::exists(f)) return {StageStatus::start, "after its inputs"};
    return stage_status(stage(c), ctx.fresh_for(name()));
  }
  StageResult run(RunContext& ctx, const StageResults&) override {
    TrainConfig c = cfg_;
    NE_CHECK(!spec_.patch || spec_.patch(c, ctx), Error, "stage {}: its inputs' files are missing", name());
    if (spec_.wait_for_lock) wait_until_free(c);
    StageResult r;
    r.result = run_stage(stage(c), ctx.fresh_for(name()), ctx.process, [&](const RunOptions& ro) {
      return spec_.setup ? Trainer(c, ro, spec_.setup(c, ctx)).run() : run_training(c, ro);
    });
    r.wall_s[name()] = r.result.value("wall_s", 0.0);
    const auto dir = std::filesystem::path(c.out) / c.name;
    r.expert = dir / "expert.pt";
    r.test_scores = dir / "test_scores.npy";
    const std::string modality = data::modality_name(c.modality);
    if (spec_.rows == TrainNodeSpec::Rows::expert) {
      r.rows.push_back(summary_row(spec_.method, modality, r.result["expert"], r.result["selected"]));
      if (r.result.contains("noise_rate_estimate")) r.noise_rate_estimate = r.result["noise_rate_estimate"]["value"].get<double>();
    } else if (spec_.rows == TrainNodeSpec::Rows::best_and_last) {
      r.rows.push_back(summary_row(spec_.method, modality, r.result["best_val"], "best-val"));
      r.rows.push_back(summary_row(spec_.method, modality, r.result["last"], "last"));
      if (spec_.candidate) {
        r.candidate = spec_.method;
        r.val_acc = chosen_val_acc(r.result);
        set_last_epoch(r, r.result, dir);
      }
    }
    return r;
  }

 private:
  Stage stage(const TrainConfig& c) const {
    Stage s = train_stage(c);
    s.name = name();  // the node's (a pretrain folder's name differs)
    s.inputs = spec_.input_files;
    if (!spec_.outputs.empty()) s.outputs = spec_.outputs;
    return s;
  }
  // A shared folder another run is writing (its lock held by a live process): wait for it, then
  // the stage is usually done.
  void wait_until_free(const TrainConfig& c) const {
    const auto dir = std::filesystem::path(c.out) / c.name;
    for (int tries = 0;; ++tries) {
      if (!std::filesystem::exists(dir / "lock")) return;
      try {
        RunLock probe(dir);  // taken (and released at once) when its holder is gone
        return;
      } catch (const ConfigError& e) {
        if (tries % 30 == 0) NE_LOG_INFO("[run] stage {}: {} is being written by another run; waiting", name(), dir.string());
        std::this_thread::sleep_for(std::chrono::seconds(2));
      }
    }
  }
  TrainConfig cfg_;
  TrainNodeSpec spec_;
};

class NpcNode : public StageNode {
 public:
  NpcNode(const NpcSection& sec, const TrainConfig& base) : StageNode("npc-joint", {"ce-joint"}, true) {
    c_ = sec.npc;
    c_.ckpt = (std::filesystem::path(base.out) / "ce-joint" / "expert.pt").string();
    c_.base = base;
    c_.base.modality = data::Modality::joint;
    c_.out = std::filesystem::path(base.out) / "npc-joint";
    if (sec.batch_size > 0) c_.base.batch_size = c_.base.test_batch_size = sec.batch_size;
  }
  StageStatus status(const RunContext& ctx) const override {
    if (!std::filesystem::exists(c_.ckpt)) return {StageStatus::start, "after its inputs"};
    return stage_status(stage(), ctx.fresh_for(name()));
  }
  StageResult run(RunContext& ctx, const StageResults&) override {
    StageResult r;
    r.result = run_stage(stage(), ctx.fresh_for(name()), ctx.process, [&](const RunOptions& ro) {
      TrainOutcome o;
      o.run_dir = c_.out;
      o.result = run_npc(c_, ro);
      return o;
    });
    r.rows.push_back(summary_row("npc", "joint", r.result["npc"], "ce-joint best-val + npc"));
    return r;
  }

 private:
  Stage stage() const {
    Stage st;
    st.name = name();
    st.dir = c_.out;
    st.identity = c_.to_json();
    st.identity_file = "npc_config.json";
    st.inputs = {c_.ckpt};
    return st;
  }
  NpcConfig c_;
};

}  // namespace

std::unique_ptr<StageNode> make_train_node(TrainConfig cfg, TrainNodeSpec spec) {
  return std::make_unique<TrainNode>(std::move(cfg), std::move(spec));
}

std::unique_ptr<StageNode> make_train_node(TrainConfig cfg, std::string method, std::vector<std::string> inputs) {
  TrainNodeSpec spec;
  spec.method = std::move(method);
  spec.inputs = std::move(inputs);
  return make_train_node(std::move(cfg), std::move(spec));
}

std::unique_ptr<StageNode> make_npc_node(const NpcSection& sec, const TrainConfig& base) {
  return std::make_unique<NpcNode>(sec, base);
}

}  // namespace ne::train
