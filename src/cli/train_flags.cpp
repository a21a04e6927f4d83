#include "cli/train_flags.h"

#include "common/config_extends.h"
#include "common/config_root.h"

#include <filesystem>
#include <iostream>

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"
#include "data/synth.h"

namespace ne::cli {

void add_train_flags(cxxopts::Options& opts) {
  opts.add_options("training")("config", "JSON config file (configs/*.json)", cxxopts::value<std::string>())(
      "set", "override a config key, e.g. --set optim.lr=0.05 (repeatable)", cxxopts::value<std::vector<std::string>>())(
      "dataset", "dataset folder (default: the built-in synthetic dataset in data/synth)", cxxopts::value<std::string>())(
      "labels", "noisy label file name (labels/NAME.npy); empty = clean labels", cxxopts::value<std::string>())(
      "noise", "make and use symmetric noisy labels with this ratio", cxxopts::value<double>())(
      "noise-type", "type for --noise: symmetric | asymmetric | instance", cxxopts::value<std::string>()->default_value("symmetric"))(
      "noise-seed", "seed for --noise", cxxopts::value<std::uint64_t>()->default_value("1"))(
      "modality", "joint | bone | motion | bone_motion", cxxopts::value<std::string>())(
      "method", "ce | coteach | sop | moco (label-free pretraining: use `pretrain`)", cxxopts::value<std::string>())(
      "backbone", "ctrgcn | stgcn | hdgcn", cxxopts::value<std::string>())(
      "base-channels", "network width (64 = the paper's)", cxxopts::value<int>())(
      "epochs", "epochs", cxxopts::value<int>())("batch-size", "training batch size", cxxopts::value<int>())(
      "lr", "base learning rate", cxxopts::value<double>())(
      "optimizer", "sgd | adam", cxxopts::value<std::string>())(
      "window", "frames per sample after crop + resize", cxxopts::value<int>())(
      "forget-rate", "co-teaching tau: a number in [0, 1), true (the label file's noise ratio, the default), knn (the "
      "kNN noise-rate estimate in the --init-from encoder's label-free embedding, before training), confident "
      "(confident learning on the networks after --warmup-epochs) or auto (knn with --init-from, else confident)",
      cxxopts::value<std::string>())(
      "warmup-epochs", "co-teaching: epochs on every sample before the forget-rate ramp; SOP: epochs before u and v learn", cxxopts::value<int>())(
      "small-loss-debias", "co-teaching: rank by CE + log of the batch's mean predicted probability of the label "
      "(a net that favours a class keeps no more of its samples; default: plain CE, the reference)")(
      "lr-u", "sop: learning rate of the per-sample u (plain SGD, constant)", cxxopts::value<double>())(
      "lr-v", "sop: learning rate of the per-sample v (plain SGD, constant)", cxxopts::value<double>())(
      "sop-balance", "sop: class-balance weight lambda_B (0 = plain SOP)", cxxopts::value<double>())(
      "sop-consistency", "sop: consistency weight lambda_C (SOP+: KL to a second, strongly augmented view)", cxxopts::value<double>())(
      "val-fraction", "validation hold-out of the training data", cxxopts::value<double>())(
      "seed", "random seed", cxxopts::value<std::uint64_t>())(
      "device", "cpu | cuda | cuda:N", cxxopts::value<std::string>())(
      "name", "run name (run directory OUT/NAME)", cxxopts::value<std::string>())(
      "out", "runs directory", cxxopts::value<std::string>())(
      "report-test-best", "also evaluate the test set every epoch and report its best epoch (peeking; paper comparison)")(
      "checkpoint-every", "also checkpoint every N steps inside an epoch", cxxopts::value<int>())(
      "nan-policy", "a step with a NaN/Inf loss: stop (keep the last checkpoint) | skip-batch (update nothing, go on)",
      cxxopts::value<std::string>())(
      "parallel-nets", "a co-teaching pair's two networks (the CM-MoE's gate + joint expert, bone + motion experts) "
      "side by side on two threads, the same numbers: auto (on the CPU when 2 x --threads fits the cores) | on | off",
      cxxopts::value<std::string>())(
      "precision", "forward passes in fp32 | bf16 (mixed: convolutions and matrix products in bf16, losses and "
      "weights fp32; a CPU without bf16 instructions falls back to fp32 with a warning) | fp16 (CUDA only)",
      cxxopts::value<std::string>())(
      "recompute", "recompute each TCN-GCN unit's activations in the backward pass instead of keeping them "
      "(less memory for large batches, one more forward pass; the same numbers)")(
      "init-from", "warm start: load this pretrained backbone (a `pretrain` run's encoder.pt, or a classifier "
      "checkpoint) into every network, the classifier head fresh (train.init_from)", cxxopts::value<std::string>())(
      "resume", "continue the run from its last checkpoint")("overwrite", "start the run over")(
      "dump-config", "print the resolved config and exit");
}

void apply_set(train::TrainConfig& cfg, const std::string& kv) {
  auto eq = kv.find('=');
  NE_CHECK(eq != std::string::npos && eq > 0, ConfigError, "--set expects key=value, got '{}'", kv);
  const std::string key = kv.substr(0, eq), val = kv.substr(eq + 1);
  auto v = nlohmann::json::parse(val, nullptr, false);
  if (v.is_discarded()) v = val;
  nlohmann::json patch = nlohmann::json::object();
  nlohmann::json* cur = &patch;
  std::size_t start = 0;
  for (;;) {
    auto dot = key.find('.', start);
    std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (dot == std::string::npos) {
      (*cur)[part] = v;
      break;
    }
    cur = &(*cur)[part];
    start = dot + 1;
  }
  cfg.merge_json(patch, "--set " + kv);
}

bool dump_config_if_asked(const cxxopts::ParseResult& r, const nlohmann::json& resolved) {
  if (!r.count("dump-config")) return false;
  std::cout << resolved.dump(2) << std::endl;
  return true;
}

std::string default_dataset() { return data::ensure_default_synth_dataset(); }

train::TrainConfig train_config_from_flags(const cxxopts::ParseResult& r, train::TrainConfig cfg) {
  if (r.count("config")) {
    const auto path = r["config"].as<std::string>();
    auto j = read_config(path);  // its "extends" chain applied
    ConfigRoot::take(j, path).resolve_keys(j, train_config_path_keys());  // its "root" (docs/configs.md)
    cfg.merge_json(j, path);
  }
  if (r.count("set"))
    for (const auto& kv : r["set"].as<std::vector<std::string>>()) apply_set(cfg, kv);
  if (r.count("dataset")) cfg.dataset = r["dataset"].as<std::string>();
  if (r.count("labels")) cfg.labels = r["labels"].as<std::string>();
  if (r.count("modality")) cfg.modality = data::parse_modality(r["modality"].as<std::string>());
  if (r.count("method")) cfg.method.name = train::parse_method_kind(r["method"].as<std::string>());
  if (r.count("backbone")) cfg.model.backbone = models::parse_backbone(r["backbone"].as<std::string>());
  if (r.count("base-channels")) cfg.model.base_channels = r["base-channels"].as<int>();
  if (r.count("epochs")) cfg.epochs = r["epochs"].as<int>();
  if (r.count("batch-size")) cfg.batch_size = r["batch-size"].as<int>();
  if (r.count("lr")) cfg.optim.lr = r["lr"].as<double>();
  if (r.count("optimizer")) cfg.optim.name = train::parse_optimizer_kind(r["optimizer"].as<std::string>());
  if (r.count("window")) cfg.data.window = r["window"].as<int>();
  if (r.count("forget-rate")) cfg.method.forget_rate = train::ForgetRate::parse(r["forget-rate"].as<std::string>());
  if (r.count("warmup-epochs")) cfg.method.warmup_epochs = r["warmup-epochs"].as<int>();
  if (r.count("small-loss-debias")) cfg.method.small_loss_debias = true;
  if (r.count("lr-u")) cfg.method.lr_u = r["lr-u"].as<double>();
  if (r.count("lr-v")) cfg.method.lr_v = r["lr-v"].as<double>();
  if (r.count("sop-balance")) cfg.method.sop_balance = r["sop-balance"].as<double>();
  if (r.count("sop-consistency")) cfg.method.sop_consistency = r["sop-consistency"].as<double>();
  if (r.count("val-fraction")) cfg.val_fraction = r["val-fraction"].as<double>();
  if (r.count("seed")) cfg.seed = r["seed"].as<std::uint64_t>();
  if (r.count("device")) cfg.device = r["device"].as<std::string>();
  if (r.count("name")) cfg.name = r["name"].as<std::string>();
  if (r.count("out")) cfg.out = r["out"].as<std::string>();
  if (r.count("report-test-best")) cfg.report_test_best = true;
  if (r.count("checkpoint-every")) cfg.checkpoint_every_steps = r["checkpoint-every"].as<int>();
  if (r.count("nan-policy")) cfg.nan_policy = train::parse_nan_policy(r["nan-policy"].as<std::string>());
  if (r.count("parallel-nets")) cfg.parallel_nets = train::parse_parallel_nets(r["parallel-nets"].as<std::string>());
  if (r.count("precision")) {
    cfg.precision = parse_precision(r["precision"].as<std::string>());
    if (cfg.precision == Precision::fp32) cfg.precision.reset();  // stored as absent (config.h)
  }
  if (r.count("init-from")) cfg.init_from = r["init-from"].as<std::string>();
  if (r.count("recompute")) cfg.recompute = true;
  if (r.count("threads")) cfg.threads = r["threads"].as<int>();
  if (cfg.dataset.empty()) cfg.dataset = default_dataset();
  return cfg;
}

}  // namespace ne::cli
