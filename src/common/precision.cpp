#include "common/precision.h"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "common/error.h"

namespace ne {

std::string precision_name(Precision p) {
  switch (p) {
    case Precision::fp32: return "fp32";
    case Precision::bf16: return "bf16";
    case Precision::fp16: return "fp16";
  }
  return "?";
}

Precision parse_precision(const std::string& s) {
  for (auto p : {Precision::fp32, Precision::bf16, Precision::fp16})
    if (s == precision_name(p)) return p;
  throw ConfigError("unknown precision '" + s + "' (valid: fp32, bf16, fp16)");
}

namespace {
bool cpuinfo_has_bf16_flag() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("flags", 0) != 0) continue;
    std::istringstream words(line.substr(line.find(':') + 1));
    std::string w;
    while (words >> w)
      if (w == "avx512_bf16" || w == "amx_bf16") return true;
    return false;  // the first processor's flags are every processor's
  }
  return false;
}
}  // namespace

bool cpu_has_bf16() {
  const char* force = std::getenv("NE_FORCE_NO_BF16");
  if (force && std::string(force) == "1") return false;
  static const bool has = cpuinfo_has_bf16_flag();
  return has;
}

}  // namespace ne
