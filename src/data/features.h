#pragma once
// Modalities on batched tensors of shape (N, C, T, V, M).
//   joint       the coordinates as stored
//   bone        bone[v1] = joint[v1] - joint[v2] for the dataset's bone pairs (others zero)
//   motion      m[:, :, t] = x[:, :, t+1] - x[:, :, t], last frame zero (joint motion)
//   bone_motion the motion of the bone stream
#include <torch/torch.h>

#include <string>
#include <vector>

#include "common/skeleton_layout.h"

namespace ne::data {

enum class Modality { joint, bone, motion, bone_motion };
Modality parse_modality(const std::string& s);  // joint|bone|motion|bone_motion (also j, b, m, bm)
const char* modality_name(Modality m);

torch::Tensor to_bone(const torch::Tensor& x, const SkeletonLayout& layout);
torch::Tensor to_motion(const torch::Tensor& x);
torch::Tensor make_modality(const torch::Tensor& joints, Modality m, const SkeletonLayout& layout);

}  // namespace ne::data
