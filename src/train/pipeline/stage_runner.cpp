#include <torch/torch.h>

#include "train/pipeline/stage_runner.h"

#include <chrono>

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"

#include <fmt/format.h>

namespace ne::train {

namespace {
// Keys that do not change a finished stage's numbers, absent from the identities of stages run
// before they existed (so those stay done).
nlohmann::json without_inert_keys(nlohmann::json j) {
  if (!j.is_object()) return j;
  j.erase("nan_policy");
  j.erase("parallel_nets");  // speed only: the numbers are the same either way
  for (auto& [k, v] : j.items()) v = without_inert_keys(v);  // e.g. NPC's nested base config
  return j;
}
}  // namespace

StageStatus stage_status(const Stage& s, bool fresh) {
  const auto id_path = s.dir / s.identity_file;
  bool same = false;
  std::string why = "not run yet";
  if (std::filesystem::exists(id_path)) {
    auto stored = json::read_file(id_path);
    try {
      if (s.complete) stored = s.complete(stored);
      same = without_inert_keys(stored) == without_inert_keys(s.identity);
      if (!same) why = "its configuration changed";
    } catch (const std::exception& e) {
      NE_LOG_INFO("[run] stage {}: {} is not a config of today's ({}): the stage starts over", s.name,
                  id_path.string(), e.what());
      why = "its stored configuration is not one of today's";
    }
  }
  if (fresh) return {StageStatus::start, "--fresh"};
  if (!same) return {StageStatus::start, why, std::filesystem::exists(id_path)};
  for (const auto& o : s.outputs)
    if (!std::filesystem::exists(s.dir / o))
      return {std::filesystem::exists(s.dir / "state.pt") ? StageStatus::resume : StageStatus::start,
              fmt::format("{} is missing", o), true};
  for (const auto& in : s.inputs)
    if (std::filesystem::last_write_time(s.dir / "result.json") < std::filesystem::last_write_time(in))
      return {StageStatus::start, fmt::format("its input {} is newer", in.string()), true};
  return {StageStatus::done, ""};
}

nlohmann::json run_stage(const Stage& s, bool fresh, const ProcessContext& proc,
                         const std::function<TrainOutcome(const RunOptions&)>& run) {
  proc.parallel->barrier();  // multi-process jobs: every rank sees rank 0's finished files before deciding
  const auto st = stage_status(s, fresh);
  if (st.kind == StageStatus::done) {
    NE_LOG_INFO("[run] stage {}: done already, skipped ({}/result.json)", s.name, s.dir.string());
    return json::read_file(s.dir / "result.json");
  }
  RunOptions ro;
  ro.context = proc;
  ro.resume = st.kind == StageStatus::resume;
  ro.overwrite = !ro.resume;
  NE_LOG_INFO("[run] stage {}: {}", s.name, ro.resume ? "resuming" : "starting");
  // starting over: an earlier run's outputs and resume state go first, so that this run, if it is
  // interrupted, is never taken for done (its identity is written at its start) and never
  // resumed from another run's state
  if (ro.overwrite && proc.writes()) {
    std::error_code ec;
    std::filesystem::remove(s.dir / "result.json", ec);
    std::filesystem::remove(s.dir / "state.pt", ec);
    for (const auto& o : s.outputs) std::filesystem::remove(s.dir / o, ec);
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto out = run(ro);
  NE_CHECK(!out.interrupted, Error, "interrupted during stage {}: rerun the same command to continue", s.name);
  // this sitting's wall time of the stage (a resumed stage: the time since the resume)
  out.result["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (proc.writes()) json::write_file(s.dir / "result.json", out.result);
  return out.result;
}

nlohmann::json complete_train_config(const nlohmann::json& stored) {
  TrainConfig c;
  c.merge_json(stored, "stored stage config");
  return c.to_json();
}

Stage train_stage(const TrainConfig& cfg) {
  Stage s;
  s.name = cfg.name;
  s.dir = std::filesystem::path(cfg.out) / cfg.name;
  s.identity = cfg.to_json();
  s.complete = complete_train_config;
  return s;
}

nlohmann::json run_train_stage(const TrainConfig& cfg, bool fresh,
                               const std::function<TrainOutcome(const RunOptions&)>& run) {
  return run_stage(train_stage(cfg), fresh, ProcessContext::of_process(), run);
}

}  // namespace ne::train
