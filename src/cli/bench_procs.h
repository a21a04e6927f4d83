#pragma once
// `noiseerasar bench --procs N`: data-parallel scaling. Launches N copies of this binary as a
// Gloo job (RANK / WORLD_SIZE / MASTER_* on 127.0.0.1), each timing training steps with batch B,
// `threads` intra-op threads and the gradient all-reduce, against one process with N x threads
// threads and batch N x B (the same global batch). Reports samples/s of both and their ratio.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::cli {

struct ProcsBench {
  int procs = 2, threads = 1, batch = 16;
  std::vector<std::string> args;  // the bench arguments to pass on (model, frames, steps, ...)
  bool sync_bn = false;
};

nlohmann::json run_procs_bench(const ProcsBench& b);  // {single: {...}, multi: {...}, scaling}
std::string format_procs_bench(const nlohmann::json& j);

}  // namespace ne::cli
