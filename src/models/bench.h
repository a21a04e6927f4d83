#pragma once
// The backbone benchmark behind `noiseerasar bench`: times eval forwards (inference mode) and
// full training steps (forward, backward, SGD-Nesterov) on random input after warm-up steps.
#include <functional>
#include <string>
#include <vector>

#include "models/factory.h"

namespace ne::models {

struct BenchOptions {
  ModelSpec spec;
  int batch = 16, frames = 64, steps = 5, warmup = 2;
  std::string mode = "both";   // infer | train | both
  std::string device = "cpu";
  std::string profile;         // per-operator trace prefix (empty: none)
  // replaces loss.backward() in every training step (a multi-process benchmark's backward with
  // its gradient all-reduce)
  std::function<void(const torch::Tensor& loss, const std::vector<torch::Tensor>& params)> backward;
};

struct BenchResult {
  std::string mode;
  double ms_per_step = 0, samples_per_s = 0, gflops_per_s = 0, peak_rss_mb = 0;
};

struct BenchReport {
  std::vector<BenchResult> results;
  double macs_per_sample = 0;
  int threads = 0;
  std::string device, topo;
};

BenchReport run_bench(const BenchOptions& o);  // throws ConfigError on bad options

}  // namespace ne::models
