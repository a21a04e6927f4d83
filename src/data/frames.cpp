#include "data/frames.h"

#include <vector>

namespace ne::data {

int count_valid_frames(const float* x, int C, int T, int V, int M) {
  // layout (C, T, V, M): frame t of channel c is the contiguous block x[(c*T + t)*V*M ...]
  const int vm = V * M;
  std::vector<double> sums(static_cast<std::size_t>(T), 0.0);
  for (int c = 0; c < C; ++c)
    for (int t = 0; t < T; ++t) {
      const float* p = x + (static_cast<std::int64_t>(c) * T + t) * vm;
      double s = 0;
      for (int k = 0; k < vm; ++k) s += p[k];
      sums[t] += s;
    }
  int n = 0;
  for (int t = 0; t < T; ++t) n += sums[t] != 0.0;
  return n;
}

}  // namespace ne::data
