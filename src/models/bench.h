#pragma once
// The backbone benchmark behind `noiseerasar bench`: times eval forwards (inference mode) and
// full training steps (forward, backward, SGD-Nesterov) on random input after warm-up steps.
#include <functional>
#include <string>
#include <vector>

#include "common/precision.h"
#include "models/factory.h"

namespace ne::models {

struct BenchOptions {
  ModelSpec spec;
  int batch = 16, frames = 64, steps = 5, warmup = 2;
  std::string mode = "both";   // infer | train | both
  std::string device = "cpu";
  std::string profile;         // per-operator trace prefix (empty: none)
  Precision precision = Precision::fp32;  // the forward passes' (models/autocast.h)
  bool measure_mm = true;      // time a 2048^2 matrix product in that precision (the reference rate)
  // training steps with activation recomputation (models/recompute.h); GFLOP/s still counts the
  // model's own work (3 forward passes' MACs a step), not the recompute's extra forward
  bool recompute = false;
  // replaces loss.backward() in every training step (a multi-process benchmark's backward with
  // its gradient all-reduce)
  std::function<void(const torch::Tensor& loss, const std::vector<torch::Tensor>& params)> backward;
};

struct BenchResult {
  std::string mode;
  double ms_per_step = 0, samples_per_s = 0, gflops_per_s = 0, peak_rss_mb = 0;
  double mm_fraction = 0;  // gflops_per_s / BenchReport::mm_gflops_per_s (0: not measured)
};

struct BenchReport {
  std::vector<BenchResult> results;
  double macs_per_sample = 0;
  int threads = 0;
  std::string device, topo;
  Precision precision = Precision::fp32;  // in force (bf16 falls back to fp32 on CPUs without it)
  bool recompute = false;
  double mm_gflops_per_s = 0;             // torch::mm, 2048^2, in `precision`, this process (0: not measured)
};

BenchReport run_bench(const BenchOptions& o);  // throws ConfigError on bad options
// GFLOP/s of torch::mm on two n x n matrices in `p` (fp32, bf16, fp16) on `device`: the best of
// `reps` timed products after one untimed one.
double mm_gflops_per_s(Precision p, const torch::Device& device, int64_t n = 2048, int reps = 5);

}  // namespace ne::models
