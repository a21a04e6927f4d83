#include "data/ucla_feeder.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

namespace ne::data {

void ucla_transform(const float* src, int T, int V, int M, int valid, bool train, int window, Rng& rng, float* dst) {
  const int L = std::max(1, valid);
  auto at = [&](const float* x, int c, int t, int v, int m, int TT) {
    return x[((static_cast<std::size_t>(c) * TT + t) * V + v) * M + m];
  };
  // 3x3 view transform (identity at test time)
  double Mx[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (train) {
    const double ax = (rng.randint(121) - 60) * M_PI / 180.0, ay = (rng.randint(121) - 60) * M_PI / 180.0;
    const double s = rng.uniform(0.5, 1.5);
    const double rx[9] = {1, 0, 0, 0, std::cos(ax), std::sin(ax), 0, -std::sin(ax), std::cos(ax)};
    const double ry[9] = {std::cos(ay), 0, -std::sin(ay), 0, 1, 0, std::sin(ay), 0, std::cos(ay)};
    double rxs[9];
    for (int i = 0; i < 9; ++i) rxs[i] = rx[i] * s;  // Rx * S (S = s I)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double acc = 0;
        for (int k = 0; k < 3; ++k) acc += ry[i * 3 + k] * rxs[k * 3 + j];
        Mx[i * 3 + j] = acc;
      }
  }
  // centre (joint idx 1 of the first frame, person 0), transform, per-axis min/max
  const double c0[3] = {at(src, 0, 0, 1, 0, T), at(src, 1, 0, 1, 0, T), at(src, 2, 0, 1, 0, T)};
  std::vector<double> pts(static_cast<std::size_t>(L) * V * M * 3);
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (int t = 0; t < L; ++t)
    for (int v = 0; v < V; ++v)
      for (int m = 0; m < M; ++m) {
        const double p[3] = {at(src, 0, t, v, m, T) - c0[0], at(src, 1, t, v, m, T) - c0[1], at(src, 2, t, v, m, T) - c0[2]};
        double* q = &pts[((static_cast<std::size_t>(t) * V + v) * M + m) * 3];
        for (int j = 0; j < 3; ++j) {
          q[j] = p[0] * Mx[0 * 3 + j] + p[1] * Mx[1 * 3 + j] + p[2] * Mx[2 * 3 + j];  // row vector times M
          lo[j] = std::min(lo[j], q[j]);
          hi[j] = std::max(hi[j], q[j]);
        }
      }
  // temporal positions
  std::vector<int> frames(window);
  if (train) {
    const std::int64_t P = 100LL * L;
    std::unordered_set<std::int64_t> chosen;  // Floyd's sampling without replacement
    for (std::int64_t j = P - window; j < P; ++j) {
      std::int64_t r = rng.randint(j + 1);
      if (!chosen.insert(r).second) chosen.insert(j);
    }
    // random.sample returns the drawn *values* (frame indices q mod L), and the reference sorts
    // those: the window is in temporal order (sorting the positions instead shuffles the frames)
    int k = 0;
    for (std::int64_t q : chosen) frames[k++] = static_cast<int>(q % L);
    std::sort(frames.begin(), frames.end());
  } else {
    const double step = window > 1 ? (L - 1) / static_cast<double>(window - 1) : 0.0;
    for (int k = 0; k < window; ++k) frames[k] = k == window - 1 ? L - 1 : static_cast<int>(k * step);
  }
  for (int k = 0; k < window; ++k)
    for (int v = 0; v < V; ++v)
      for (int m = 0; m < M; ++m) {
        const double* q = &pts[((static_cast<std::size_t>(frames[k]) * V + v) * M + m) * 3];
        for (int c = 0; c < 3; ++c) {
          const double span = hi[c] - lo[c];
          const double n = span > 0 ? (q[c] - lo[c]) / span : 0.0;
          dst[((static_cast<std::size_t>(c) * window + k) * V + v) * M + m] = static_cast<float>(2 * n - 1);
        }
      }
}

}  // namespace ne::data
