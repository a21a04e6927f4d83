#include <torch/torch.h>

#include "stream/stream_bench.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "common/error.h"
#include "common/rng.h"
#include "stream/session.h"

namespace ne::stream {
namespace {

// n frames of random coordinates in [-1, 1] as JSON lines of `s`
std::string random_frames(const FrameShape& s, std::int64_t n) {
  Rng rng(7);
  std::ostringstream os;
  for (std::int64_t t = 0; t < n; ++t) {
    nlohmann::json persons = nlohmann::json::array();
    for (int m = 0; m < s.persons; ++m) {
      nlohmann::json joints = nlohmann::json::array();
      for (int v = 0; v < s.joints; ++v) {
        nlohmann::json xyz = nlohmann::json::array();
        for (int c = 0; c < s.channels; ++c) xyz.push_back(rng.uniform(-1.0, 1.0));
        joints.push_back(xyz);
      }
      persons.push_back(joints);
    }
    os << nlohmann::json{{"frame", t}, {"persons", persons}}.dump() << '\n';
  }
  return os.str();
}

}  // namespace

double quantile_ms(std::vector<double> ms, double q) {
  if (ms.empty()) return 0;
  std::sort(ms.begin(), ms.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(ms.size())));
  return ms[std::min(ms.size() - 1, rank > 0 ? rank - 1 : 0)];
}

nlohmann::json StreamBenchResult::to_json() const {
  return {{"windows", windows}, {"p50_ms", p50_ms},   {"p99_ms", p99_ms},
          {"mean_ms", mean_ms}, {"max_ms", max_ms}, {"windows_per_s", windows_per_s}};
}

StreamBenchResult run_stream_bench(StreamPredictor& p, const StreamBenchOptions& o) {
  NE_CHECK(o.windows >= 1 && o.warmup >= 0, ConfigError, "bench --stream: --windows >= 1 and --warmup >= 0 required");
  SessionOptions so;
  so.shape = p.shape();
  so.plan = o.plan;
  const std::int64_t n = so.plan.first_due() + static_cast<std::int64_t>(o.plan.hop) * (o.warmup + o.windows - 1);
  std::istringstream in(random_frames(so.shape, n));
  std::ostringstream out, err;
  run_session(in, out, err, so, [&](const float* x, int w, int valid) { return p.scores(x, w, valid); });
  std::vector<double> ms;
  std::istringstream lines(out.str());
  for (std::string line; std::getline(lines, line);) ms.push_back(nlohmann::json::parse(line).at("latency_ms"));
  NE_CHECK(static_cast<int>(ms.size()) == o.warmup + o.windows, Error, "bench --stream: {} windows, expected {} ({})",
           ms.size(), o.warmup + o.windows, err.str());
  ms.erase(ms.begin(), ms.begin() + o.warmup);
  StreamBenchResult r;
  r.windows = static_cast<int>(ms.size());
  r.p50_ms = quantile_ms(ms, 0.5);
  r.p99_ms = quantile_ms(ms, 0.99);
  r.mean_ms = std::accumulate(ms.begin(), ms.end(), 0.0) / ms.size();
  r.max_ms = *std::max_element(ms.begin(), ms.end());
  r.windows_per_s = 1000.0 / r.mean_ms;
  return r;
}

}  // namespace ne::stream
