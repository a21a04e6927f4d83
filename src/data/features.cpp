#include <torch/torch.h>

#include "data/features.h"

#include "common/error.h"

namespace ne::data {

torch::Tensor to_bone(const torch::Tensor& x, const SkeletonLayout& layout) {
  TORCH_CHECK(x.dim() == 5 && x.size(3) == layout.num_joints, "to_bone: expected (N, C, T, V=", layout.num_joints,
              ", M), got ", x.sizes());
  std::vector<std::int64_t> other(layout.num_joints);
  std::vector<float> mask(layout.num_joints, 0.f);
  for (int v = 0; v < layout.num_joints; ++v) other[v] = v;
  for (auto [v1, v2] : layout.bone_pairs) {
    other[v1] = v2;
    mask[v1] = 1.f;
  }
  auto idx = torch::tensor(other, torch::kLong).to(x.device());
  auto m = torch::tensor(mask).to(x.device()).view({1, 1, 1, -1, 1});
  return (x - x.index_select(3, idx)) * m;
}

torch::Tensor to_motion(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 5, "to_motion: expected (N, C, T, V, M), got ", x.sizes());
  auto out = torch::zeros_like(x);
  const auto T = x.size(2);
  if (T > 1) out.narrow(2, 0, T - 1).copy_(x.narrow(2, 1, T - 1) - x.narrow(2, 0, T - 1));
  return out;
}

torch::Tensor make_modality(const torch::Tensor& joints, Modality m, const SkeletonLayout& layout) {
  switch (m) {
    case Modality::joint: return joints;
    case Modality::bone: return to_bone(joints, layout);
    case Modality::motion: return to_motion(joints);
    case Modality::bone_motion: return to_motion(to_bone(joints, layout));
  }
  return joints;
}

}  // namespace ne::data
