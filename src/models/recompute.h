#pragma once
// Activation recomputation (issue 30, --recompute): a unit's output is computed without keeping its
// intermediate activations, and the backward pass runs the unit again from its saved input to get
// them (PyTorch's reentrant torch.utils.checkpoint). The trunk (CTR-GCN, HD-GCN, the MoE gate) and
// ST-GCN apply it per TCN-GCN unit while training, so a step keeps about one tensor per unit
// instead of a dozen, for one more forward pass of compute.
//   - the same numbers: the recompute sees the forward's autocast state (precision) and the unit's
//     buffers as they were (BatchNorm's running statistics are updated once, not twice); a unit
//     must be deterministic (no dropout inside it: the trunk's dropout is after the units).
//   - off for evaluation and whenever grad mode is off (nothing to recompute).
#include <torch/torch.h>

#include <cstdint>
#include <functional>

namespace ne::models {

// Process-wide, like the forward precision: set once per run from the config (`recompute`).
void set_recompute(bool on);
bool recompute_enabled();

// Units run again by backward passes so far in this process (tests, bench).
std::int64_t units_recomputed();

using UnitFn = std::function<torch::Tensor(const torch::Tensor&)>;

// f(x) for module `unit` (whose buffers f may update): recomputed in the backward pass when
// recompute_enabled(), unit.is_training() and grad mode is on; otherwise f(x) as is.
torch::Tensor recomputed(torch::nn::Module& unit, const UnitFn& f, const torch::Tensor& x);

}  // namespace ne::models
