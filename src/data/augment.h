#pragma once
// CTR-GCN feeder transforms on batches (feeders/tools.py semantics), as tensor ops.
#include <torch/torch.h>

#include <vector>

#include "common/rng.h"

namespace ne::data {

// The frames each sample keeps: [start, start + length) of its valid prefix.
struct CropPlan {
  std::vector<std::int64_t> start, length;
};

// valid_crop_resize's crop. Test (train == false): bias = floor((1 - test_p) * valid / 2) frames
// cut at both ends. Train: p ~ U(p_min, p_max); length = min(max(floor(valid * p), min_crop), valid);
// start ~ U{0 .. valid - length}. Draws 2 numbers per sample from rng (train only).
CropPlan plan_crop(const std::vector<std::int32_t>& valid, bool train, double p_min, double p_max, double test_p,
                   int min_crop, Rng& rng);

// Crops (N, C, T, V, M) by the plan and resizes each crop to `window` frames by linear
// interpolation (align_corners = False, half-pixel centres), i.e. F.interpolate bilinear on the
// (C*V*M) x length image as the reference does.
torch::Tensor crop_resize(const torch::Tensor& x, const CropPlan& plan, int window);

// random_rot: per sample three angles ~ U(-theta, theta), R = Rz * Ry * Rx in the reference's
// sign convention, applied to every xyz vector (x must have C = 3). Draws 3 numbers per sample.
torch::Tensor random_rotate(const torch::Tensor& x, double theta, Rng& rng);
torch::Tensor rotation_matrix(double ax, double ay, double az);  // (3, 3) float

// Zeroes each joint of each sample (all channels, frames and persons) with probability p: the
// strong view's "Cutout" (not in any reference). Draws V numbers per sample.
torch::Tensor drop_joints(const torch::Tensor& x, double p, Rng& rng);

}  // namespace ne::data
