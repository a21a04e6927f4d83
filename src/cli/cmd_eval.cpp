// noiseerasar eval --ckpt CKPT --dataset DIR [--modality M] [--split test] [--eval-out DIR] [--knn [--knn-k K] [--agreement-out FILE]]
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/eval_knn.h"
#include "cli/train_flags.h"
#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "data/dataset.h"
#include "models/checkpoint_io.h"
#include "train/engine/evaluator.h"
#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "models/autocast.h"
#include "train/engine/device.h"
#include "train/methods/moe.h"

namespace ne::cli {
namespace {

int run_eval(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Evaluate a classifier or CM-MoE checkpoint: top-1/top-5, per-class accuracy, "
                                 "confusion matrix, scores");
  opts.add_options("eval")("ckpt", "checkpoint (classifier .pt, or a run's moe expert.pt with --moe)", cxxopts::value<std::string>())(
      "moe", "the checkpoint is a CM-MoE")("split", "split", cxxopts::value<std::string>()->default_value("test"))(
      "eval-out", "write scores.npy, confusion.csv and metrics.json here (--knn: knn.json)", cxxopts::value<std::string>())(
      "each-expert", "with --moe: also each of the MoE's own experts alone (as trained with the gate, or frozen); "
      "--eval-out gets scores_<modality>.npy (scores_joint.npy, scores_bone.npy, scores_motion.npy)");
  add_knn_eval_flags(opts);
  add_train_flags(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("ckpt"), ConfigError, "--ckpt is required");
  auto cfg = train_config_from_flags(r);
  if (dump_config_if_asked(r, cfg.to_json())) return 0;
  models::apply_precision(cfg.precision_value(), train::parse_device(cfg.device));  // --precision
  if (r.count("knn")) return run_knn_eval(r, cfg);
  data::Dataset ds(cfg.dataset);
  const auto device = train::parse_device(cfg.device);
  const auto& sp = ds.split(r["split"].as<std::string>());
  const int K = ds.meta().num_classes;
  NE_CHECK(!r.count("each-expert") || r.count("moe"), ConfigError, "--each-expert needs --moe");
  train::EvalResult res;
  train::SingleProcess one;  // eval runs in one process
  std::vector<std::pair<std::string, train::EvalResult>> each;  // --each-expert
  if (r.count("moe")) {
    auto moe = train::load_moe(r["ckpt"].as<std::string>(), device);
    std::vector<data::Modality> mods;  // the experts', in the gate's order
    for (const auto& name : moe->names) mods.push_back(data::parse_modality(name));
    data::Loader l(sp, ds.meta().layout, train::loader_options(cfg, false, mods));
    res = train::evaluate(one, l, [&](const data::Batch& b) {
      std::vector<torch::Tensor> xs;
      for (const auto& x : b.x) xs.push_back(x.to(device));
      return moe->forward(xs).logits;
    }, K, true);
    if (r.count("each-expert"))
      for (std::size_t k = 0; k < mods.size(); ++k)
        each.emplace_back(moe->names[k], train::evaluate(one, l, [&](const data::Batch& b) {
          return moe->experts[k]->forward(b.x[k].to(device));
        }, K, true));
  } else {
    auto [spec, net] = models::load_classifier(r["ckpt"].as<std::string>(), device);
    NE_CHECK(spec.num_classes == K, ConfigError, "{} has {} classes, the dataset {}", r["ckpt"].as<std::string>(),
             spec.num_classes, K);
    net->train(false);
    data::Loader l(sp, ds.meta().layout, train::loader_options(cfg, false, {cfg.modality}));
    res = train::evaluate(one, l, [&](const data::Batch& b) { return net->forward(b.x[0].to(device)); }, K, true);
  }
  std::cout << fmt::format("{} on {} ({} samples): top-1 {:.2f}%  top-5 {:.2f}%\n", r["ckpt"].as<std::string>(),
                           sp.name(), sp.size(), 100 * res.top1, 100 * res.top5);
  for (int c = 0; c < K; ++c)
    std::cout << fmt::format("  class {:>3} {:<28} {:6.2f}%\n", c,
                             c < static_cast<int>(ds.meta().class_names.size()) ? ds.meta().class_names[c] : "",
                             100 * res.per_class[c]);
  for (const auto& [name, e] : each)
    std::cout << fmt::format("  expert {:<6} alone: top-1 {:.2f}%  top-5 {:.2f}%\n", name, 100 * e.top1, 100 * e.top5);
  if (r.count("eval-out")) {
    std::filesystem::path out = r["eval-out"].as<std::string>();
    fs::ensure_dir(out);
    train::write_scores(out / "scores.npy", res.scores);
    for (const auto& [name, e] : each) train::write_scores(out / fmt::format("scores_{}.npy", name), e.scores);
    train::write_confusion_csv(out / "confusion.csv", res, ds.meta().class_names);
    auto metrics = res.to_json();
    for (const auto& [name, e] : each) metrics["experts"][name] = {{"top1", e.top1}, {"top5", e.top5}};
    json::write_file(out / "metrics.json", metrics);
  }
  return 0;
}

NE_COMMAND("eval", "evaluate a checkpoint on a split (scores, per-class accuracy, confusion)", run_eval);

}  // namespace
}  // namespace ne::cli
