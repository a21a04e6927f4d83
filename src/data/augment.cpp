#include <torch/torch.h>

#include "data/augment.h"

#include <cmath>

#include "common/error.h"

namespace ne::data {

CropPlan plan_crop(const std::vector<std::int32_t>& valid, bool train, double p_min, double p_max, double test_p,
                   int min_crop, Rng& rng) {
  CropPlan plan;
  for (auto v32 : valid) {
    const std::int64_t v = std::max<std::int64_t>(1, v32);
    std::int64_t start, len;
    if (!train) {
      const auto bias = static_cast<std::int64_t>((1.0 - test_p) * static_cast<double>(v) / 2.0);
      start = bias;
      len = std::max<std::int64_t>(1, v - 2 * bias);
    } else {
      const double p = rng.uniform() * (p_max - p_min) + p_min;
      len = std::min<std::int64_t>(std::max<std::int64_t>(static_cast<std::int64_t>(std::floor(v * p)), min_crop), v);
      start = rng.randint(v - len + 1);
    }
    plan.start.push_back(start);
    plan.length.push_back(len);
  }
  return plan;
}

torch::Tensor crop_resize(const torch::Tensor& x, const CropPlan& plan, int window) {
  TORCH_CHECK(x.dim() == 5, "crop_resize: expected (N, C, T, V, M), got ", x.sizes());
  const auto N = x.size(0), C = x.size(1), T = x.size(2), V = x.size(3), M = x.size(4);
  TORCH_CHECK(static_cast<std::int64_t>(plan.start.size()) == N, "crop plan has ", plan.start.size(), " entries for ", N,
              " samples");
  auto i0 = torch::empty({N, window}, torch::kLong), i1 = torch::empty({N, window}, torch::kLong);
  auto lam = torch::empty({N, window}, torch::kFloat);
  auto p0 = i0.accessor<std::int64_t, 2>(), p1 = i1.accessor<std::int64_t, 2>();
  auto pl = lam.accessor<float, 2>();
  for (std::int64_t n = 0; n < N; ++n) {
    const std::int64_t L = plan.length[n], s = plan.start[n];
    TORCH_CHECK(s >= 0 && L >= 1 && s + L <= T, "crop [", s, ", ", s + L, ") outside ", T, " frames");
    const float scale = static_cast<float>(L) / static_cast<float>(window);
    for (int j = 0; j < window; ++j) {
      float src = scale * (j + 0.5f) - 0.5f;
      if (src < 0) src = 0;
      auto a = static_cast<std::int64_t>(src);
      if (a > L - 1) a = L - 1;
      const std::int64_t b = a < L - 1 ? a + 1 : a;
      p0[n][j] = s + a;
      p1[n][j] = s + b;
      pl[n][j] = src - static_cast<float>(a);
    }
  }
  auto flat = x.reshape({N, C, T, V * M});
  auto dev = x.device();
  auto g0 = i0.to(dev).view({N, 1, window, 1}).expand({N, C, window, V * M});
  auto g1 = i1.to(dev).view({N, 1, window, 1}).expand({N, C, window, V * M});
  auto l = lam.to(dev).view({N, 1, window, 1});
  auto a = flat.gather(2, g0), b = flat.gather(2, g1);
  return (a + (b - a) * l).view({N, C, window, V, M});
}

torch::Tensor rotation_matrix(double ax, double ay, double az) {
  const float cx = std::cos(ax), sx = std::sin(ax), cy = std::cos(ay), sy = std::sin(ay), cz = std::cos(az),
              sz = std::sin(az);
  auto rx = torch::tensor({1.f, 0.f, 0.f, 0.f, cx, sx, 0.f, -sx, cx}).view({3, 3});
  auto ry = torch::tensor({cy, 0.f, -sy, 0.f, 1.f, 0.f, sy, 0.f, cy}).view({3, 3});
  auto rz = torch::tensor({cz, sz, 0.f, -sz, cz, 0.f, 0.f, 0.f, 1.f}).view({3, 3});
  return rz.matmul(ry).matmul(rx);
}

// 2-D skeletons (C = 2): the rotation in the x-y plane, one angle a ~ U(-theta, theta) per sample
// (one draw), R = [[cos a, sin a], [-sin a, cos a]]: the x-y block of the reference's Rz. The 3-D
// rotation about x or y has no 2-D counterpart (it would need the missing depth).
torch::Tensor random_rotate(const torch::Tensor& x, double theta, Rng& rng) {
  TORCH_CHECK(x.dim() == 5 && (x.size(1) == 3 || x.size(1) == 2), "random_rotate: expected (N, 3, T, V, M) or (N, 2, T, V, M), got ",
              x.sizes());
  const auto N = x.size(0);
  std::vector<torch::Tensor> rs;
  rs.reserve(N);
  if (x.size(1) == 2) {
    for (std::int64_t n = 0; n < N; ++n) {
      const double a = rng.uniform(-theta, theta);
      const float c = static_cast<float>(std::cos(a)), s = static_cast<float>(std::sin(a));
      rs.push_back(torch::tensor({c, s, -s, c}).view({2, 2}));
    }
    auto R = torch::stack(rs).to(x.device());  // (N, 2, 2)
    return torch::bmm(R, x.reshape({N, 2, -1})).view(x.sizes());
  }
  for (std::int64_t n = 0; n < N; ++n) {
    double a[3];
    for (auto& v : a) v = rng.uniform(-theta, theta);
    rs.push_back(rotation_matrix(a[0], a[1], a[2]));
  }
  auto R = torch::stack(rs).to(x.device());  // (N, 3, 3)
  auto flat = x.reshape({N, 3, -1});
  return torch::bmm(R, flat).view(x.sizes());
}

torch::Tensor drop_joints(const torch::Tensor& x, double p, Rng& rng) {
  TORCH_CHECK(x.dim() == 5, "drop_joints: expected (N, C, T, V, M), got ", x.sizes());
  const auto N = x.size(0), V = x.size(3);
  auto keep = torch::empty({N, 1, 1, V, 1}, torch::kFloat);
  auto k = keep.accessor<float, 5>();
  for (std::int64_t n = 0; n < N; ++n)
    for (std::int64_t v = 0; v < V; ++v) k[n][0][0][v][0] = rng.uniform() < p ? 0.f : 1.f;
  return x * keep.to(x.device());
}

}  // namespace ne::data
