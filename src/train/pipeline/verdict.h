#pragma once
// The pipeline's answer when it cannot beat plain training: of the methods' final models (ce,
// sop, their +pretrain rows, NoiseEraSAR) the one with the highest accuracy on the noisy
// validation split. Under symmetric noise that accuracy is (1 - r) a + r / (C - 1) (1 - a), which
// grows with the true accuracy a for r < (C - 1) / C, so the highest is the best in expectation;
// with few validation samples two models may not be told apart (the verdict says so: a difference
// under two standard errors). Ties keep the earlier (simpler) method.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "train/pipeline/stage_node.h"

namespace ne::train {

// {"choice", "checkpoint", "val_acc": {method: acc}, "val_samples", "resolved", "noiseerasar_below"}; null when
// fewer than two candidates report a validation accuracy.
nlohmann::json pipeline_verdict(const std::vector<std::string>& order, const StageResults& results,
                                std::int64_t val_samples);
// One paragraph for summary.md ("" for a null verdict).
std::string format_verdict_md(const nlohmann::json& verdict);

}  // namespace ne::train
