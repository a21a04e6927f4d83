// noiseerasar train: one network (ce, sop) or a co-teaching pair (coteach) on one modality.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/dist_flags.h"
#include "dist/world.h"
#include "cli/train_flags.h"
#include "common/error.h"
#include "data/dataset.h"
#include "train/engine/fault_injection.h"
#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "train/engine/device.h"
#include "train/methods/factory.h"
#include "train/pipeline/noise_labels.h"
#include "train/pretrain/knn_forget_rate.h"

namespace ne::cli {
namespace {

int run_train(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Train a backbone on one modality with a noisy-label method (ce | coteach | sop)");
  add_train_flags(opts);
  add_dist_flags(opts);
  opts.add_options("testing")("abort-after-steps", "kill the process (SIGKILL) after N steps, to test --resume",
                              cxxopts::value<std::int64_t>())(
      "test-nan-at-step", "put one NaN into the input of global step N (epoch x batches + batch), to test --nan-policy",
      cxxopts::value<std::int64_t>())(
      "test-rank-weights", "every process writes its final weights to DIR/rank<R>.pt, to test multi-process runs",
      cxxopts::value<std::string>());
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  auto cfg = train_config_from_flags(r);
  init_distributed(r, cfg.device);
  if (r.count("noise")) {
    noise::NoiseOptions o;
    o.type = noise::parse_noise_type(r["noise-type"].as<std::string>());
    o.ratio = r["noise"].as<double>();
    o.seed = r["noise-seed"].as<std::uint64_t>();
    data::Dataset ds(cfg.dataset);
    cfg.labels = dist::is_writer() ? train::ensure_noisy_labels(ds, o) : train::noise_label_name(o);
    dist::barrier();  // rank 0 wrote the label file
  }
  if (!r.count("name") && cfg.name == "train")
    cfg.name = fmt::format("{}-{}-{}{}", train::to_string(cfg.method.name), models::backbone_name(cfg.model.backbone),
                           data::modality_name(cfg.modality),
                           cfg.labels.empty() ? "-clean" : "-" + cfg.labels);
  if (dump_config_if_asked(r, cfg.to_json())) return 0;
  train::RunOptions ro;
  ro.resume = r.count("resume") > 0;
  // forget rate "knn" (or "auto" with --init-from): the label-free estimate, before the first step
  train::resolve_knn_forget_rate(cfg, ro.resume, dist::is_writer());
  ro.overwrite = r.count("overwrite") > 0;
  train::FaultPlan faults;  // the testing options: one observer, installed only when asked
  if (r.count("abort-after-steps")) faults.abort_after_steps = r["abort-after-steps"].as<std::int64_t>();
  if (r.count("test-nan-at-step")) faults.nan_at_step = r["test-nan-at-step"].as<std::int64_t>();
  if (r.count("test-rank-weights")) faults.rank_weights_dir = r["test-rank-weights"].as<std::string>();
  if (auto f = train::fault_injection(faults)) ro.observers.push_back(f);
  auto out = train::run_training(cfg, ro);
  if (out.interrupted) return 130;
  if (dist::is_writer() && out.result.contains("encoder"))  // method moco: label-free, no classifier
    std::cout << fmt::format("{}: encoder {}\n", cfg.name, (out.run_dir / "encoder.pt").string());
  else if (dist::is_writer())
    std::cout << fmt::format("{}: test top-1 {:.2f}% top-5 {:.2f}% (best-val epoch), last epoch {:.2f}%; run dir {}\n",
                           cfg.name, 100 * out.result["best_val"]["top1"].get<double>(),
                           100 * out.result["best_val"]["top5"].get<double>(),
                           100 * out.result["last"]["top1"].get<double>(), out.run_dir.string());
  return 0;
}

NE_COMMAND("train", "train a network (ce, coteach, sop) on one modality", run_train);

}  // namespace
}  // namespace ne::cli
