#pragma once
// The optional `baselines` stage of `run` configs: the denoising baselines SOP (trained by the
// loop) and NPC (post-hoc on the pipeline's ce-joint expert), on the joint modality.
//   "baselines": {"methods": ["sop", "npc"], "sop": {TrainConfig overrides}, "npc": {NpcSection}}
// (the section's keys: BaselinesSection in pipeline_config.h)
// Each stage is skipped when its result.json exists for the same configuration (unless fresh).
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "train/config.h"
#include "train/pipeline/pipeline_config.h"

namespace ne::train {

// base: the pipeline's base config (dataset, labels, out = run root, "train" section applied);
// ce_expert: the ce-joint expert checkpoint. Returns summary rows {"method", "modality", "top1",
// "top5", "selected"}.
nlohmann::json run_baselines_stage(const BaselinesSection& section, const TrainConfig& base,
                                   const std::filesystem::path& ce_expert, bool fresh, const std::string& what);

}  // namespace ne::train
