#include <torch/torch.h>

#include "train/pretrain/views.h"

#include "common/error.h"
#include "data/augment.h"

namespace ne::train {

torch::Tensor temporal_crop(const torch::Tensor& x, int pad_ratio, Rng& rng) {
  const auto T = x.size(2);
  const std::int64_t pad = pad_ratio > 0 ? T / pad_ratio : 0;
  if (pad == 0) return x;
  const auto start = rng.randint(2 * pad + 1);
  auto head = x.narrow(2, 0, pad).flip({2}), tail = x.narrow(2, T - pad, pad).flip({2});
  return torch::cat({head, x, tail}, 2).narrow(2, start, T);
}

torch::Tensor shear(const torch::Tensor& x, double amplitude, Rng& rng) {
  const auto C = x.size(1);
  if (amplitude <= 0 || (C != 2 && C != 3)) return x;
  auto S = torch::eye(C, torch::kFloat);
  auto s = S.accessor<float, 2>();
  for (std::int64_t i = 0; i < C; ++i)
    for (std::int64_t j = 0; j < C; ++j)
      if (i != j) s[i][j] = static_cast<float>(rng.uniform(-amplitude, amplitude));
  return S.to(x.device()).matmul(x.reshape({C, -1})).view(x.sizes());
}

torch::Tensor axis_mask(const torch::Tensor& x, double p, Rng& rng) {
  if (p <= 0 || rng.uniform() >= p) return x;
  auto keep = torch::ones({1, x.size(1), 1, 1, 1}, torch::kFloat);
  keep[0][rng.randint(x.size(1))] = 0.f;
  return x * keep.to(x.device());
}

torch::Tensor augment_view(const torch::Tensor& x, const PretrainConfig& p, std::vector<Rng>& rngs) {
  NE_CHECK(x.dim() == 5 && x.size(0) == static_cast<std::int64_t>(rngs.size()), Error,
           "augment_view: a (N, C, T, V, M) batch with one generator per sample, got {} for {} generators",
           c10::str(x.sizes()), rngs.size());
  const auto C = x.size(1);
  std::vector<torch::Tensor> rows;
  rows.reserve(rngs.size());
  for (std::int64_t n = 0; n < x.size(0); ++n) {
    auto& rng = rngs[n];
    auto v = temporal_crop(x.narrow(0, n, 1), p.temporal_pad, rng);
    v = shear(v, p.shear, rng);
    if (p.rot_theta > 0 && (C == 2 || C == 3)) v = data::random_rotate(v, p.rot_theta, rng);
    if (p.joint_mask > 0) v = data::drop_joints(v, p.joint_mask, rng);
    v = axis_mask(v, p.axis_mask, rng);
    rows.push_back(v);
  }
  return torch::cat(rows).contiguous();
}

}  // namespace ne::train
