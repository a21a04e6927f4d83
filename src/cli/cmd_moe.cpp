// noiseerasar moe: CM-MoE fine-tuning of a gate over three experts on the clean set.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/dist_flags.h"
#include "cli/train_flags.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/npy.h"
#include "data/per_modality.h"
#include "train/pipeline/moe_finetuner.h"

namespace ne::cli {
namespace {

int run_moe(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Train the CM-MoE gate over the joint/bone/motion experts on the clean set "
                                 "(defaults: SGD Nesterov lr 0.01, wd 5e-4, 10 epochs, batch 32)");
  for (const auto m : data::kStreams)  // --joint, --bone, --motion
    opts.add_options("moe")(data::modality_name(m), fmt::format("{} expert", data::modality_name(m)),
                            cxxopts::value<std::string>());
  opts.add_options("moe")(
      "clean", "clean_indices.npy from `select` (default: all training samples)", cxxopts::value<std::string>())(
      "unfreeze-experts", "train the experts with the gate (the reference code)")(
      "cache-experts", "frozen experts: compute their logits once on the un-augmented clean set")(
      "fuse", "logits (reference code) | probs (paper Eq. 2)", cxxopts::value<std::string>()->default_value("logits"))(
      "gate-width", "gate base channels", cxxopts::value<int>()->default_value("64"))(
      "noise-correction", "forward loss correction for symmetric noise at this rate left in the clean set "
                          "(0: plain cross-entropy)", cxxopts::value<double>()->default_value("0"));
  add_train_flags(opts);
  add_dist_flags(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  auto cfg = train_config_from_flags(r, train::moe_defaults(train::TrainConfig{}));
  init_distributed(r, cfg.device);
  if (!r.count("name") && cfg.name == "train") cfg.name = "moe";
  train::MoeConfig mc;
  for (const auto m : data::kStreams)
    if (r.count(data::modality_name(m))) mc.experts.set(m, r[data::modality_name(m)].as<std::string>());
  NE_CHECK(!mc.experts.empty(), ConfigError, "give the experts the gate fuses: one or more of --joint, --bone, --motion");
  mc.unfreeze_experts = r.count("unfreeze-experts") > 0;
  mc.cache_experts = r.count("cache-experts") > 0;
  mc.fuse = models::parse_moe_fuse(r["fuse"].as<std::string>());
  mc.gate_base_channels = r["gate-width"].as<int>();
  mc.noise_correction = r["noise-correction"].as<double>();
  if (r.count("forget-rate")) {  // the training flag: here the share of each batch's largest losses dropped
    NE_CHECK(cfg.method.forget_rate.is_given(), ConfigError,
             "moe --forget-rate takes a number in [0, 1) (small-loss fine-tuning; 0: every sample), not \"{}\"",
             r["forget-rate"].as<std::string>());
    mc.forget_rate = cfg.method.forget_rate.value;
  }
  mc.validate();
  auto resolved = cfg.to_json();
  resolved["moe"] = config::section_to_json(mc);  // the options; the wiring beside them
  for (const auto& [m, path] : mc.experts) resolved["moe"][data::modality_name(m)] = path.string();
  resolved["moe"]["clean"] = r.count("clean") ? r["clean"].as<std::string>() : std::string();
  if (dump_config_if_asked(r, resolved)) return 0;
  std::vector<std::int64_t> clean;
  if (r.count("clean")) clean = npy::load<std::int64_t>(r["clean"].as<std::string>());
  train::RunOptions ro;
  ro.resume = r.count("resume") > 0;
  ro.overwrite = r.count("overwrite") > 0;
  auto out = train::MoeFineTuner(cfg, mc, clean).run(ro);
  if (out.interrupted) return 130;
  std::cout << fmt::format("CM-MoE: test top-1 {:.2f}% (best-val), last {:.2f}%; run dir {}\n",
                           100 * out.result["best_val"]["top1"].get<double>(),
                           100 * out.result["last"]["top1"].get<double>(), out.run_dir.string());
  return 0;
}

NE_COMMAND("moe", "train the Cross-Modal Mixture-of-Experts gate on the clean set", run_moe);

}  // namespace
}  // namespace ne::cli
