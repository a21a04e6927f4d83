#include <torch/torch.h>

#include "cli/dist_flags.h"

#include "common/fs.h"
#include "common/log.h"
#include "dist/launch_env.h"
#include "dist/world.h"
#include "models/sync_norm.h"

namespace ne::cli {

void add_dist_flags(cxxopts::Options& opts) {
  opts.add_options("distributed (under torchrun, srun, or with RANK/WORLD_SIZE/MASTER_ADDR/MASTER_PORT set)")(
      "dist-backend", "auto (gloo on CPU, nccl on CUDA) | gloo | nccl", cxxopts::value<std::string>()->default_value("auto"))(
      "dist-timeout", "seconds a process waits for the others (rendezvous and every collective) before it fails",
      cxxopts::value<int>()->default_value("300"))(
      "sync-bn", "BatchNorm statistics over the global batch (default: per process, as PyTorch DDP)")(
      "scale-lr", "multiply the learning rate by the number of processes (linear scaling with the global batch)")(
      "bucket-cap-mb", "gradient all-reduce bucket size in MiB (as DDP's bucket_cap_mb; the first bucket at most 1 MiB); "
      "each bucket starts as soon as backward has its gradients",
      cxxopts::value<double>()->default_value("25"));
}

void init_distributed(const cxxopts::ParseResult& r, const std::string& device) {
  const auto env = dist::read_launch_env();
  dist::Options o;
  o.backend = r["dist-backend"].as<std::string>();
  o.timeout_s = r["dist-timeout"].as<int>();
  o.sync_bn = r.count("sync-bn") > 0;
  o.scale_lr = r.count("scale-lr") > 0;
  o.bucket_cap_mb = r["bucket-cap-mb"].as<double>();
  dist::init(env, o, device.rfind("cuda", 0) == 0);
  if (!dist::active()) return;
  // who writes is the run's ProcessContext (train/engine/process_context.h): its writes() is rank 0
  if (!dist::is_writer() && log::level() == log::Level::info) log::set_level(log::Level::quiet);
  log::set_prefix(fmt::format("[rank {}] ", dist::rank()));
  if (o.sync_bn)
    models::set_norm_reducer([](torch::Tensor& t) { dist::allreduce_sum(t); });
}

}  // namespace ne::cli
