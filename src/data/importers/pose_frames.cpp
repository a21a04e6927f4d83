#include "data/importers/pose_frames.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "common/error.h"
#include "common/log.h"

namespace ne::data::import {

void PoseBuffer::clear() { std::fill(v_.begin(), v_.end(), 0.0); }

void finish_poses(PoseBuffer& b, double offset, int M, float* out) {
  NE_CHECK(M >= 1 && M <= kPersonSlots, ConfigError, "persons must be in 1..{}, got {}", kPersonSlots, M);
  const int T = b.frames(), V = b.joints();
  for (int t = 0; t < T; ++t) {
    std::array<double, kPersonSlots> sum{};
    for (int p = 0; p < kPersonSlots; ++p)
      for (int j = 0; j < V; ++j) {
        double* q = b.at(t, p, j);
        q[0] -= offset;
        q[1] -= offset;
        if (q[2] == 0) q[0] = q[1] = 0;
        sum[p] += q[2];
      }
    std::array<int, kPersonSlots> order;
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int c) { return sum[a] > sum[c]; });
    for (int m = 0; m < M; ++m)
      for (int j = 0; j < V; ++j) {
        const double* q = b.at(t, order[m], j);
        for (int c = 0; c < 3; ++c)
          out[((static_cast<std::size_t>(c) * T + t) * V + j) * M + m] = static_cast<float>(q[c]);
      }
  }
}

double finite_number(const nlohmann::json& v, const std::string& where) {
  NE_CHECK(v.is_number(), DataError, "{}: not a number ({})", where, v.type_name());
  const double x = v.get<double>();
  NE_CHECK(std::isfinite(x), DataError, "{}: not a finite number", where);
  return x;
}

void skip_or_rethrow(const DataError& e, bool skip_bad, const char* importer, Report& rep) {
  if (!skip_bad) throw;
  NE_LOG_WARN("[{}] skipping {}", importer, e.what());
  rep.skipped.push_back(e.what());
}

std::string first_names(const std::vector<std::string>& names) {
  const std::size_t shown = std::min<std::size_t>(names.size(), 10);
  return join({names.begin(), names.begin() + static_cast<std::ptrdiff_t>(shown)}) + (shown < names.size() ? ", ..." : "");
}

}  // namespace ne::data::import
