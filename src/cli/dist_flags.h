#pragma once
// Multi-process flags of `train`, `moe` and `run` (--dist-backend, --dist-timeout, --sync-bn,
// --scale-lr) and joining the job the launcher's environment describes (dist/launch_env.h).
#include <cxxopts.hpp>

#include <string>

namespace ne::cli {

void add_dist_flags(cxxopts::Options& opts);
// Joins the job when WORLD_SIZE (or SLURM_NTASKS) > 1: the process group (rank 0 the only
// writer: each run's ProcessContext::writes(), train/engine/process_context.h), log lines of the other ranks prefixed and warnings-only,
// BatchNorm reduction with --sync-bn. `device` picks the default backend (cuda: nccl).
void init_distributed(const cxxopts::ParseResult& r, const std::string& device);

}  // namespace ne::cli
