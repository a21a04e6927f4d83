#include "data/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "common/error.h"

namespace ne::data {

std::string format_summary(const Dataset& ds, bool scan, const std::string& label_name) {
  const auto& m = ds.meta();
  std::string out;
  out += fmt::format("dataset:    {} ({})\n", m.name, ds.dir().string());
  if (!m.benchmark.empty()) out += fmt::format("benchmark:  {}\n", m.benchmark);
  out += fmt::format("classes:    {}\n", m.num_classes);
  out += fmt::format("joints:     {} (graph {}, centre joint {} 1-based, {} edges)\n", m.joints(), m.layout.name,
                     m.layout.center + 1, m.layout.inward.size());
  out += fmt::format("persons:    {} (M)\nchannels:   {} (units {})\nmax frames: {} (T)\n", m.persons, m.channels,
                     m.units, m.max_frames);
  std::vector<std::vector<std::int64_t>> per_class(m.splits.size(), std::vector<std::int64_t>(m.num_classes, 0));
  for (std::size_t s = 0; s < m.splits.size(); ++s) {
    const auto& sp = ds.split(m.splits[s].name);
    for (auto y : sp.labels()) per_class[s][y]++;
    std::vector<int> f(sp.frames().begin(), sp.frames().end());
    std::sort(f.begin(), f.end());
    double mean = f.empty() ? 0.0 : std::accumulate(f.begin(), f.end(), 0.0) / f.size();
    out += fmt::format("split {:<6} {} samples; valid frames min {} / median {} / mean {:.1f} / max {}\n", sp.name(),
                       sp.size(), f.empty() ? 0 : f.front(), f.empty() ? 0 : f[f.size() / 2], mean,
                       f.empty() ? 0 : f.back());
    if (scan) {
      std::vector<std::int64_t> by_persons(m.persons + 1, 0);
      std::vector<float> buf(sp.sample_floats());
      const int T = m.max_frames, V = m.joints(), M = m.persons, C = m.channels;
      for (std::int64_t i = 0; i < sp.size(); ++i) {
        sp.copy_sample(i, buf.data());  // throws on NaN/Inf, naming file and sample
        sp.release(i);
        int present = 0;
        for (int p = 0; p < M; ++p) {
          bool nz = false;
          for (int c = 0; c < C && !nz; ++c)
            for (int t = 0; t < T && !nz; ++t)
              for (int v = 0; v < V && !nz; ++v) nz = buf[((static_cast<std::size_t>(c) * T + t) * V + v) * M + p] != 0.f;
          present += nz;
        }
        by_persons[present]++;
      }
      out += "           all values finite; samples by persons present:";
      for (int p = 0; p <= M; ++p) out += fmt::format(" {}:{}", p, by_persons[p]);
      out += "\n";
    }
    if (!label_name.empty() && sp.name() == "train") {
      auto noisy = ds.noisy_labels(label_name, sp.name());
      std::int64_t same = 0;
      for (std::size_t i = 0; i < noisy.size(); ++i) same += noisy[i] == sp.labels()[i];
      out += fmt::format("           labels/{}: {} of {} differ from the true labels ({:.2f}%)\n", label_name,
                         noisy.size() - same, noisy.size(), 100.0 * (noisy.size() - same) / std::max<size_t>(1, noisy.size()));
    }
  }
  out += "\nclass  name                          ";
  for (const auto& s : m.splits) out += fmt::format("{:>8}", s.name);
  out += "\n";
  for (int k = 0; k < m.num_classes; ++k) {
    std::string nm = k < static_cast<int>(m.class_names.size()) ? m.class_names[k] : "";
    if (nm.size() > 29) nm = nm.substr(0, 29);
    out += fmt::format("{:>5}  {:<30}", k, nm);
    for (std::size_t s = 0; s < m.splits.size(); ++s) out += fmt::format("{:>8}", per_class[s][k]);
    out += "\n";
  }
  return out;
}

}  // namespace ne::data
