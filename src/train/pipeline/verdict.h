#pragma once
// The pipeline's answer when it cannot beat plain training: of the methods' final models (ce,
// sop, their +pretrain rows, NoiseEraSAR) the one with the highest accuracy on the noisy
// validation split. Under symmetric noise that accuracy is (1 - r) a + r / (C - 1) (1 - a), which
// grows with the true accuracy a for r < (C - 1) / C, so the highest is the best in expectation;
// with few validation samples two models may not be told apart (the verdict says so: a difference
// under two standard errors). Ties keep the earlier (simpler) method.
// Which checkpoint: each method's own choice (best-val by default) on a validation split of at least
// kVerdictMinValForEpochs samples; on a smaller one the last epoch's. There 2 SE of an accuracy
// exceed 0.1, so epochs within 10 points cannot be told apart, and the best-val epoch is the
// maximum of about 30 such noisy estimates, biased up by about SE x sqrt(2 ln 30) ~ 2.6 SE: it
// picks noise, and the comparison favours the noisiest curve. The last epoch is one unbiased
// estimate per method, of the model its recipe's schedule was fixed for.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "train/pipeline/stage_node.h"

namespace ne::train {

inline constexpr std::int64_t kVerdictMinValForEpochs = 100;

// {"choice", "checkpoint", "epoch": "selected" | "last", "val_acc": {method: acc}, "val_samples",
// "resolved", "noiseerasar_below"}; null when
// fewer than two candidates report a validation accuracy.
nlohmann::json pipeline_verdict(const std::vector<std::string>& order, const StageResults& results,
                                std::int64_t val_samples);
// One paragraph for summary.md ("" for a null verdict).
std::string format_verdict_md(const nlohmann::json& verdict);

}  // namespace ne::train
