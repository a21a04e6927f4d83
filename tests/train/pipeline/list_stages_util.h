#pragma once
// `run --list-stages` on a run config written into a test's folder: {"name", "dataset", "out"}
// followed by `body` (more keys, each ending with what JSON needs after it: no trailing comma).
#include <fstream>
#include <string>

#include "test_util.h"

namespace ne::test {

inline RunResult list_stages(const TempDir& d, const std::string& name, const std::string& dataset,
                             const std::string& body) {
  const auto cfg = d / (name + ".json");
  std::ofstream(cfg) << R"({"name": ")" << name << R"(", "dataset": ")" << dataset << R"(", "out": ")"
                     << d.path.string() << R"(", )" << body << "}";
  return run_cli("run --list-stages --config " + cfg.string());
}

}  // namespace ne::test
