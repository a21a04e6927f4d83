// noiseerasar npc --ckpt CLASSIFIER.pt --dataset DIR [--labels NAME] [--modality M] [--epochs 10]
//                 [--lr 1e-3] [--prior-norm 5] [--beta 1] [--knn 10] --out RUNDIR
// NPC (Noisy Prediction Calibration), post-hoc on any trained classifier; see train/npc_run.h.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/train_flags.h"
#include "common/error.h"
#include "train/baselines/npc/npc_run.h"
#include "train/engine/fault_injection.h"

namespace ne::cli {
namespace {

int run_npc_cmd(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "NPC: calibrate a trained classifier's predictions with a generative model of "
                                 "p(y | yhat, x) and a KNN prior (post-hoc; the classifier is not changed)");
  opts.add_options("npc")("ckpt", "the trained classifier checkpoint (required)", cxxopts::value<std::string>())(
      "dataset", "dataset folder (default: the built-in synthetic dataset)", cxxopts::value<std::string>())(
      "labels", "the noisy label name the classifier was trained on (recorded; NPC itself uses only the "
                "classifier's predictions)", cxxopts::value<std::string>())(
      "modality", "joint | bone | motion | bone_motion (default: the classifier run's)", cxxopts::value<std::string>())(
      "window", "frames per sample (default: the classifier run's config.json, else 64)", cxxopts::value<int>())(
      "epochs", "training epochs of the generative model", cxxopts::value<int>()->default_value("10"))(
      "min-steps", "train at least this many steps (more epochs on small datasets; 0 = exactly --epochs)",
      cxxopts::value<std::int64_t>()->default_value("1000"))(
      "lr", "Adam learning rate", cxxopts::value<double>()->default_value("1e-3"))(
      "batch-size", "batch size", cxxopts::value<int>())(
      "prior-norm", "rho: Dirichlet prior mass on the KNN class", cxxopts::value<double>()->default_value("5"))(
      "beta", "KL weight", cxxopts::value<double>()->default_value("1"))(
      "knn", "neighbours of the KNN prior", cxxopts::value<int>()->default_value("10"))(
      "seed", "random seed", cxxopts::value<std::uint64_t>())(
      "device", "cpu | cuda | cuda:N", cxxopts::value<std::string>())(
      "out", "output folder (required)", cxxopts::value<std::string>())(
      "resume", "continue an interrupted run in --out from its checkpoint (otherwise it starts over)");
  opts.add_options("testing")("abort-after-steps", "kill the process (SIGKILL) after N steps, to test --resume",
                              cxxopts::value<std::int64_t>());
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  apply_common(r);
  NE_CHECK(r.count("ckpt"), ConfigError, "npc: --ckpt is required");
  NE_CHECK(r.count("out"), ConfigError, "npc: --out is required");
  train::NpcConfig c;
  c.ckpt = r["ckpt"].as<std::string>();
  NE_CHECK(std::filesystem::exists(c.ckpt), ConfigError, "npc: --ckpt {} does not exist", c.ckpt);
  c.base = train::npc_base_config(c.ckpt);
  if (r.count("dataset")) c.base.dataset = r["dataset"].as<std::string>();
  if (c.base.dataset.empty()) c.base.dataset = default_dataset();
  if (r.count("labels")) c.base.labels = r["labels"].as<std::string>();
  if (r.count("modality")) c.base.modality = data::parse_modality(r["modality"].as<std::string>());
  if (r.count("window")) c.base.data.window = r["window"].as<int>();
  if (r.count("batch-size")) c.base.batch_size = c.base.test_batch_size = r["batch-size"].as<int>();
  if (r.count("seed")) c.base.seed = r["seed"].as<std::uint64_t>();
  if (r.count("device")) c.base.device = r["device"].as<std::string>();
  if (r.count("threads")) c.base.threads = r["threads"].as<int>();
  c.epochs = r["epochs"].as<int>();
  c.lr = r["lr"].as<double>();
  c.min_steps = r["min-steps"].as<std::int64_t>();
  c.prior_norm = r["prior-norm"].as<double>();
  c.beta = r["beta"].as<double>();
  c.knn = r["knn"].as<int>();
  c.out = r["out"].as<std::string>();
  train::RunOptions ro;
  ro.resume = r.count("resume") > 0;
  ro.overwrite = !ro.resume;
  train::FaultPlan faults;  // testing: one observer, installed only when asked
  if (r.count("abort-after-steps")) faults.abort_after_steps = r["abort-after-steps"].as<std::int64_t>();
  if (auto f = train::fault_injection(faults)) ro.observers.push_back(f);
  auto res = train::run_npc(c, ro);
  std::cout << fmt::format("npc: calibrated test top-1 {:.2f}% top-5 {:.2f}% (classifier {:.2f}%) -> {}\n",
                           100 * res["top1"].get<double>(), 100 * res["top5"].get<double>(),
                           100 * res["classifier"]["top1"].get<double>(), c.out.string());
  return 0;
}

NE_COMMAND("npc", "NPC: post-hoc noisy prediction calibration of a trained classifier", run_npc_cmd);

}  // namespace
}  // namespace ne::cli
