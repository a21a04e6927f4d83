#pragma once
// Modalities (data/kinds.h) on batched tensors of shape (N, C, T, V, M).
#include <torch/torch.h>

#include <string>
#include <vector>

#include "common/skeleton_layout.h"
#include "data/kinds.h"

namespace ne::data {

torch::Tensor to_bone(const torch::Tensor& x, const SkeletonLayout& layout);
torch::Tensor to_motion(const torch::Tensor& x);
torch::Tensor make_modality(const torch::Tensor& joints, Modality m, const SkeletonLayout& layout);

}  // namespace ne::data
