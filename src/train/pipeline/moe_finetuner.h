#pragma once
// The CM-MoE stage: gate (+ frozen or fine-tuned experts) trained by the training loop on the
// clean subset with the noisy labels; reports fused accuracy and the gate weights per modality
// and per class on the test set.
#include "train/loop.h"
#include "train/methods/moe_method.h"

namespace ne::train {

// The reference recipe (moe.yaml): SGD Nesterov, lr 0.01, wd 5e-4, 10 epochs, batch 32.
TrainConfig moe_defaults(TrainConfig base);
TrainOutcome run_moe(const TrainConfig& cfg, const MoeConfig& mc, const std::vector<std::int64_t>& clean,
                     const RunOptions& ro);

}  // namespace ne::train
