#include "common/vocabulary.h"

#include <fmt/format.h>

#include <cmath>

namespace ne::vocab {

std::string method_group(const std::string& m) {
  if (m == "ce" || m == "sop" || m == "npc" || m == "noiseerasar") return m;
  if (m == "ce+pretrain") return "ce";
  if (m == "sop+pretrain") return "sop";
  if (m == "coteach" || m.rfind("coteach-", 0) == 0 || m == "ensemble" || m == "ensemble-val") return "noiseerasar";
  return "";
}

std::string noise_tag(const std::string& type, double ratio) {
  if (type == "clean" || ratio <= 0) return "clean";
  return fmt::format("{}{}", type, static_cast<int>(std::lround(100 * ratio)));
}

std::string noise_label(const std::string& type, double ratio) {
  if (type == "clean" || ratio <= 0) return "clean";
  return fmt::format("{} {}%", type, static_cast<int>(std::lround(100 * ratio)));
}

const std::vector<std::string>& stream_names() {
  static const std::vector<std::string> names = {"joint", "bone", "motion"};
  return names;
}

}  // namespace ne::vocab
