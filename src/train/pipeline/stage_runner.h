#pragma once
// One pipeline stage, run or skipped or resumed by the same rules everywhere (`run` and its
// baselines): a stage is done when its directory holds the same identity (the resolved config it
// was made with), every one of its outputs, and no input newer than its result; it resumes when
// it holds the same identity and a state.pt; otherwise it starts over. Its wall time for this
// sitting is recorded in result.json as "wall_s".
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "train/config.h"
#include "train/engine/trainer.h"

namespace ne::train {

struct Stage {
  std::string name;
  std::filesystem::path dir;
  nlohmann::json identity;             // what makes two runs of the stage the same
  std::string identity_file = "config.json";
  std::vector<std::string> outputs = {"result.json", "expert.pt"};
  std::vector<std::filesystem::path> inputs;  // e.g. the checkpoint NPC calibrates
  // Fills the keys a stored identity lacks with today's defaults before comparing (a key added to
  // the config since the stage ran has the default that does what the stage did then); a stored
  // identity it cannot read counts as different. Unset: compared as stored.
  std::function<nlohmann::json(const nlohmann::json&)> complete;
};

// Where a stage stands before it runs: done (skipped), resumable (same identity and a state.pt),
// or to start (over), with the reason in words ("config changed", "input X is newer", ...).
struct StageStatus {
  enum Kind { done, resume, start } kind = start;
  std::string why;
  bool stale = false;  // it ran before, but its configuration or an input changed, or an output is gone
};
StageStatus stage_status(const Stage& s, bool fresh);
// Returns result.json's content (read back when skipped). The run gets proc (RunOptions::context);
// only its writing process clears an old run's files and writes result.json.
nlohmann::json run_stage(const Stage& s, bool fresh, const ProcessContext& proc,
                         const std::function<TrainOutcome(const RunOptions&)>& run);
// A TrainConfig's JSON with every key it lacks set to its default.
nlohmann::json complete_train_config(const nlohmann::json& stored);
// The Stage of a training config (identity: its config.json, completed by complete_train_config).
Stage train_stage(const TrainConfig& cfg);
// A training stage of `cfg` in the processes this one joined (ProcessContext::of_process()).
nlohmann::json run_train_stage(const TrainConfig& cfg, bool fresh,
                               const std::function<TrainOutcome(const RunOptions&)>& run);

}  // namespace ne::train
