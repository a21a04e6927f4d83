#include "data/descriptors.h"

#include <cmath>

namespace ne::data {

std::vector<float> sequence_descriptors(const Split& split, const DatasetMeta& meta, int* dim) {
  const int C = meta.channels, T = meta.max_frames, V = meta.joints(), M = meta.persons;
  const int D = 2 * C * V * M;
  *dim = D;
  std::vector<float> out(static_cast<std::size_t>(split.size()) * D, 0.f);
  std::vector<float> buf(split.sample_floats());
  for (std::int64_t i = 0; i < split.size(); ++i) {
    split.copy_sample(i, buf.data());
    split.release(i);
    const int frames = std::max(1, static_cast<int>(split.frames()[i]));
    float* o = out.data() + i * D;
    for (int c = 0; c < C; ++c)
      for (int v = 0; v < V; ++v)
        for (int m = 0; m < M; ++m) {
          double s = 0, s2 = 0;
          for (int t = 0; t < frames; ++t) {
            double x = buf[((static_cast<std::size_t>(c) * T + t) * V + v) * M + m];
            s += x;
            s2 += x * x;
          }
          double mean = s / frames;
          int k = (c * V + v) * M + m;
          o[k] = static_cast<float>(mean);
          o[C * V * M + k] = static_cast<float>(std::sqrt(std::max(0.0, s2 / frames - mean * mean)));
        }
  }
  return out;
}

}  // namespace ne::data
