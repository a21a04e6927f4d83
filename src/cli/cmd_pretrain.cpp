// noiseerasar pretrain: label-free contrastive pretraining (MoCo v2) of a backbone on one
// modality of the training split; writes encoder.pt for train --init-from and eval --knn.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/train_flags.h"
#include "common/error.h"
#include "train/engine/fault_injection.h"
#include "train/engine/trainer.h"
#include "train/methods/factory.h"
#include "train/pretrain/recipe.h"

namespace ne::cli {
namespace {

void add_pretrain_flags(cxxopts::Options& opts) {
  opts.add_options("pretrain")("queue", "negatives in the MoCo queue, smaller than the training set (0 = in-batch "
                                        "negatives; default 512)", cxxopts::value<int>())(
      "momentum", "key encoder momentum (default 0.99)", cxxopts::value<double>())(
      "temperature", "InfoNCE temperature (default 0.07)", cxxopts::value<double>())(
      "knn-k", "kNN readout: neighbours (default 20)", cxxopts::value<int>())(
      "knn-every", "kNN readout every N epochs and at the last (0 = the last only; default 5)", cxxopts::value<int>());
  opts.add_options("testing")("abort-after-steps", "kill the process (SIGKILL) after N steps, to test --resume",
                              cxxopts::value<std::int64_t>());
}

void apply_pretrain_flags(const cxxopts::ParseResult& r, train::TrainConfig& cfg) {
  auto& p = cfg.pretrain.has_value() ? *cfg.pretrain : cfg.pretrain.emplace();
  if (r.count("queue")) p.queue = r["queue"].as<int>();
  if (r.count("momentum")) p.momentum = r["momentum"].as<double>();
  if (r.count("temperature")) p.temperature = r["temperature"].as<double>();
  if (r.count("knn-k")) p.knn_k = r["knn-k"].as<int>();
  if (r.count("knn-every")) p.knn_every = r["knn-every"].as<int>();
}

int run_pretrain(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Label-free contrastive pretraining (MoCo v2: two augmented views, a momentum key "
                                 "encoder, a queue of negatives) of a backbone on one modality of the training split; "
                                 "never reads a label (--labels only names the labels of the kNN readout). Writes "
                                 "OUT/NAME/encoder.pt for train --init-from and eval --knn");
  add_train_flags(opts);
  add_pretrain_flags(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(!r.count("noise"), ConfigError, "pretrain never reads labels: --noise has nothing to do (give --labels NAME "
           "to read out the kNN accuracy against those labels)");
  auto cfg = train_config_from_flags(r, train::pretrain_defaults());
  NE_CHECK(cfg.method.name == train::MethodKind::moco, ConfigError, "pretrain trains method moco, got --method {}",
           train::to_string(cfg.method.name));
  apply_pretrain_flags(r, cfg);
  if (!r.count("name") && cfg.name == "pretrain")
    cfg.name = fmt::format("pretrain-{}-{}", models::backbone_name(cfg.model.backbone), data::modality_name(cfg.modality));
  if (dump_config_if_asked(r, cfg.to_json())) return 0;
  train::RunOptions ro;
  ro.resume = r.count("resume") > 0;
  ro.overwrite = r.count("overwrite") > 0;
  train::FaultPlan faults;  // testing: one observer, installed only when asked
  if (r.count("abort-after-steps")) faults.abort_after_steps = r["abort-after-steps"].as<std::int64_t>();
  if (auto f = train::fault_injection(faults)) ro.observers.push_back(f);
  auto out = train::run_training(cfg, ro);
  if (out.interrupted) return 130;
  const auto& last = out.result["last_epoch"];
  std::cout << fmt::format("{}: encoder {}{}\n", cfg.name, (out.run_dir / "encoder.pt").string(),
                           last.contains("knn_test_top1")
                               ? fmt::format(", kNN test top-1 {:.2f}% (k = {})", 100 * last["knn_test_top1"].get<double>(),
                                             last["knn_k"].get<int>())
                               : "");
  return 0;
}

NE_COMMAND("pretrain", "label-free contrastive pretraining of a backbone (encoder.pt for --init-from)", run_pretrain);

}  // namespace
}  // namespace ne::cli
