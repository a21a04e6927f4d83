#include "data/per_modality.h"

namespace ne::data {

std::string modality_names(const std::vector<Modality>& ms, const char* sep) {
  std::string s;
  for (const auto m : ms) s += (s.empty() ? "" : sep) + std::string(modality_name(m));
  return s;
}

void check_streams(const std::vector<Modality>& ms, const std::string& what) {
  bool ok = !ms.empty();
  std::size_t next = 0;  // the position in kStreams the next modality may take, at the earliest
  for (const auto m : ms) {
    auto it = std::find(kStreams.begin(), kStreams.end(), m);
    const auto pos = static_cast<std::size_t>(it - kStreams.begin());
    ok = ok && it != kStreams.end() && pos >= next;
    next = pos + 1;
  }
  NE_CHECK(ok, ConfigError,
           "{}: modalities must list one or more of joint, bone, motion, each once and in that order (one co-taught "
           "expert each, fused by the CM-MoE gate in that order); got [{}]",
           what, modality_names(ms, ", "));
}

}  // namespace ne::data
