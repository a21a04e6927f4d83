#include <torch/torch.h>

#include "train/baselines/npc/npc_run.h"

#include "common/config_fields.h"
#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "data/dataset.h"
#include "models/checkpoint_io.h"
#include "train/baselines/npc/npc_method.h"
#include "train/baselines/npc/npc_model.h"
#include "train/engine/device.h"
#include "train/engine/evaluator.h"
#include "train/engine/loaders.h"
#include "train/engine/trainer.h"

namespace ne::train {

void NpcConfig::validate() const {
  NE_CHECK(!ckpt.empty(), ConfigError, "npc: --ckpt is required");
  NE_CHECK(!out.empty(), ConfigError, "npc: --out is required");
  NE_CHECK(epochs >= 1, ConfigError, "npc: --epochs must be >= 1, got {}", epochs);
  NE_CHECK(lr > 0, ConfigError, "npc: --lr must be > 0, got {}", lr);
  NE_CHECK(prior_norm >= 0, ConfigError, "npc: --prior-norm must be >= 0, got {}", prior_norm);
  NE_CHECK(beta >= 0, ConfigError, "npc: --beta must be >= 0, got {}", beta);
  NE_CHECK(knn >= 1, ConfigError, "npc: --knn must be >= 1, got {}", knn);
  NE_CHECK(min_steps >= 0, ConfigError, "npc: --min-steps must be >= 0, got {}", min_steps);
}

nlohmann::json NpcConfig::to_json() const {
  auto j = config::section_to_json(*this);  // the knobs, declared once in NpcConfig::fields
  j["ckpt"] = ckpt;
  j["out"] = out.string();
  j["base"] = base.to_json();
  return j;
}

TrainConfig npc_base_config(const std::string& ckpt) {
  TrainConfig c;
  auto run_cfg = std::filesystem::path(ckpt).parent_path() / "config.json";
  if (std::filesystem::exists(run_cfg)) {
    auto j = json::read_file(run_cfg);
    c.merge_json(j, run_cfg.string());
  }
  return c;
}

namespace {

struct TrainPass {
  torch::Tensor yhat, knn_class;
  double yhat_acc = 0, prior_acc = 0;
  std::int64_t representatives = 0;
};

// yhat and embeddings of every training sample, representatives per shuffled batch, KNN prior.
TrainPass classifier_pass(models::ClassifierImpl& net, const data::Split& sp, const data::Dataset& ds,
                          const NpcConfig& cfg, torch::Device dev) {
  const int K = ds.meta().num_classes;
  auto lo = loader_options(cfg.base, false, {cfg.base.modality});
  lo.shuffle = true;  // the representatives depend on the batch composition, as in the reference
  data::Loader loader(sp, ds.meta().layout, lo);
  const auto N = sp.size();
  torch::Tensor feats = torch::zeros({N, net.feature_dim()});
  auto yhat = torch::full({N}, -1, torch::kLong);
  std::vector<torch::Tensor> ref, ref_lab;
  torch::NoGradGuard ng;
  net.train(false);
  loader.start_epoch(0);
  while (auto b = loader.next()) {
    auto f = net.forward_features(b->x.at(0).to(dev));
    auto p = torch::softmax(net.classify(f), 1).cpu();
    auto yh = p.argmax(1);
    f = f.cpu().to(torch::kFloat);
    feats.index_put_({b->index}, f);
    yhat.index_put_({b->index}, yh);
    auto [rows, cls] = knn_representatives(p, yh);
    ref.push_back(f.index_select(0, rows));
    ref_lab.push_back(cls);
  }
  NE_CHECK(yhat.min().item<std::int64_t>() >= 0, Error, "npc: the training pass missed samples");
  TrainPass r;
  r.yhat = yhat;
  auto R = torch::cat(ref), RL = torch::cat(ref_lab);
  r.representatives = R.size(0);
  std::vector<torch::Tensor> cls;
  for (std::int64_t s = 0; s < N; s += 1024)
    cls.push_back(knn_predict_proba(R, RL, feats.narrow(0, s, std::min<std::int64_t>(1024, N - s)), K, cfg.knn).argmax(1));
  r.knn_class = torch::cat(cls);
  auto truth = torch::tensor(sp.labels(), torch::kLong);
  r.yhat_acc = yhat.eq(truth).to(torch::kDouble).mean().item<double>();
  r.prior_acc = r.knn_class.eq(truth).to(torch::kDouble).mean().item<double>();
  return r;
}

}  // namespace

nlohmann::json run_npc(const NpcConfig& cfg, const RunOptions& ro) {
  cfg.validate();
  const auto proc = ro.process();
  const auto dev = parse_device(cfg.base.device);
  data::Dataset ds(cfg.base.dataset);
  const int K = ds.meta().num_classes;
  auto [spec, net] = models::load_classifier(cfg.ckpt, dev);
  NE_CHECK(spec.num_classes == K, ConfigError, "npc: {} has {} classes, the dataset {} has {}", cfg.ckpt,
           spec.num_classes, cfg.base.dataset, K);
  const auto mod = cfg.base.modality;
  const auto& train_split = ds.split("train");
  fs::ensure_dir(cfg.out);
  if (proc.writes()) json::write_file(cfg.out / "npc_config.json", cfg.to_json());

  auto tp = classifier_pass(*net, train_split, ds, cfg, dev);
  NE_LOG_INFO("[npc] {} train samples: classifier accuracy {:.2f}% (vs true labels), KNN prior {:.2f}% from {} "
              "representatives", train_split.size(), 100 * tp.yhat_acc, 100 * tp.prior_acc, tp.representatives);

  // the Trainer's run: NPC's generative model on yhat, no validation hold-out, the last epoch
  TrainConfig tc = cfg.base;
  tc.name = cfg.out.filename().string();
  tc.out = cfg.out.parent_path().string();
  tc.val_fraction = 0;
  tc.expert_checkpoint = ExpertCheckpoint::last;
  tc.report_test_best = false;
  tc.optim = OptimConfig{};
  tc.optim.name = OptimizerKind::adam;
  tc.optim.lr = cfg.lr;
  tc.optim.weight_decay = 0;
  tc.schedule = ScheduleConfig{};
  tc.schedule.kind = ScheduleKind::constant;
  const std::int64_t nb = std::max<std::int64_t>(1, (train_split.size() + tc.batch_size - 1) / tc.batch_size);
  tc.epochs = static_cast<int>(std::max<std::int64_t>(cfg.epochs, (cfg.min_steps + nb - 1) / nb));
  if (tc.epochs > cfg.epochs)
    NE_LOG_INFO("[npc] {} batches per epoch: training {} epochs instead of {} to reach --min-steps {}", nb, tc.epochs,
                cfg.epochs, cfg.min_steps);
  TrainSetup setup;
  setup.modalities = {mod};
  setup.train_labels.assign(tp.yhat.data_ptr<std::int64_t>(), tp.yhat.data_ptr<std::int64_t>() + tp.yhat.numel());
  auto alpha_prior = npc_alpha_prior(tp.knn_class, K, cfg.prior_norm);
  setup.factory = [&](const TrainConfig&, const data::Dataset&, torch::Device d) -> std::unique_ptr<Method> {
    // the generative model: FE = the classifier's weights with a fresh last layer
    torch::manual_seed(derive_seed(cfg.base.seed, seed_stream::kNpcInit));
    auto fe = models::make_classifier(spec);
    {
      torch::NoGradGuard ng;
      auto dst = fe->named_parameters(true);
      for (auto& p : net->named_parameters(true)) dst[p.key()].copy_(p.value());
      auto db = fe->named_buffers(true);
      for (auto& b : net->named_buffers(true)) db[b.key()].copy_(b.value());
    }
    reset_last_layer(*fe);
    return std::make_unique<NpcMethod>(NpcModel(fe, K), net, alpha_prior, cfg.beta, tc.optim, d);
  };
  auto out = Trainer(tc, ro, setup).run();
  NE_CHECK(!out.interrupted, Error, "npc: interrupted; rerun with --resume to continue");
  if (proc.writes()) fs::copy_atomic(cfg.out / "expert.pt", cfg.out / "npc_model.pt");

  // the classifier's own test accuracy beside the calibrated one
  net->train(false);
  data::Loader test_loader(ds.split("test"), ds.meta().layout, loader_options(cfg.base, false, {mod}));
  auto cls_eval = evaluate(*proc.parallel, test_loader, [&](const data::Batch& b) { return net->forward(b.x.at(0).to(dev)); }, K, true);
  auto result = out.result;
  result["method"] = "npc";
  result["ckpt"] = cfg.ckpt;
  result["top1"] = result["last"]["top1"];
  result["top5"] = result["last"]["top5"];
  result["npc"] = result["last"];
  result["best_val"] = result["last"];
  result["classifier"] = cls_eval.to_json();
  result["train_yhat_acc"] = tp.yhat_acc;
  result["train_prior_acc"] = tp.prior_acc;
  result["representatives"] = tp.representatives;
  result["test_scores"] = "test_scores.npy (rows = test split order, log of the calibrated p(y|x))";
  if (proc.writes()) json::write_file(cfg.out / "result.json", result);
  NE_LOG_INFO("[npc] test: calibrated top-1 {:.2f}% top-5 {:.2f}% (classifier {:.2f}% / {:.2f}%) -> {}",
              100 * result["top1"].get<double>(), 100 * result["top5"].get<double>(), 100 * cls_eval.top1,
              100 * cls_eval.top5, cfg.out.string());
  return result;
}

}  // namespace ne::train
