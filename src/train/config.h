#pragma once
// The typed training configuration, parsed once from JSON (strict: unknown keys are errors that
// suggest the nearest valid key) and overridden by command-line flags. Every key is declared
// once, in the `fields` list of its struct (common/config_fields.h): JSON output, the valid-key
// lists and merging are all generated from it. Enumerations are parsed here, at the boundary; the rest of the code
// compares enums. The fully resolved config is written to the run directory.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/precision.h"
#include "data/kinds.h"
#include "models/kinds.h"
#include "train/pretrain_config.h"

namespace ne {
void to_json(nlohmann::json& j, Precision p);
void from_json(const nlohmann::json& j, Precision& p);
}  // namespace ne

namespace ne::train {

// moco: label-free contrastive pretraining of the backbone (methods/moco.h; never reads a label)
enum class MethodKind { ce, coteach, sop, moco };
enum class OptimizerKind { sgd, adam };
// Learning-rate plans of the references:
//   step    (CTR-GCN) epoch e < warmup: lr*(e+1)/warmup; then lr * gamma^(#steps <= e)
//   cosine  (HD-GCN)  linear warm-up per epoch, then cosine per iteration to lr*min_factor
//   coteach (Co-teaching / NoiseEraSAR) constant until decay_start*epochs, then linear to 0,
//           and Adam's beta1 switches from 0.9 to 0.1 at the decay start
//   constant
enum class ScheduleKind { step, cosine, coteach, constant };
// Which weights become expert.pt: the best-validation epoch of the network with the best
// validation accuracy, or the last epoch of the network with the best final validation accuracy.
enum class ExpertCheckpoint { best_val, last };
// A step whose loss (or a gradient) is NaN/Inf: stop the run with a message naming epoch and step,
// keeping the last good checkpoint (stop), or leave the weights and optimiser state untouched,
// count the batch as skipped and go on (skip_batch; an epoch whose every batch is skipped stops).
enum class NanPolicy { stop, skip_batch };
// Networks side by side on two threads (engine/pair_exec.h; the numbers are bit-identical either
// way): a co-teaching pair; the CM-MoE's gate + joint expert beside its bone + motion experts.
// on, off, or auto = on when the process runs on the CPU, alone (not a multi-process job), with
// 2 x threads <= the machine's cores and no dropout in the networks.
enum class ParallelNets { auto_, on, off };

// name <-> value; parse_* throw ConfigError naming the valid values
std::string to_string(MethodKind k);
std::string to_string(OptimizerKind k);
std::string to_string(ScheduleKind k);
std::string to_string(ExpertCheckpoint k);
std::string to_string(NanPolicy k);
std::string to_string(ParallelNets k);
MethodKind parse_method_kind(const std::string& s);
OptimizerKind parse_optimizer_kind(const std::string& s);
ScheduleKind parse_schedule_kind(const std::string& s);
ExpertCheckpoint parse_expert_checkpoint(const std::string& s);
NanPolicy parse_nan_policy(const std::string& s);
ParallelNets parse_parallel_nets(const std::string& s);
void to_json(nlohmann::json& j, MethodKind k);
void to_json(nlohmann::json& j, OptimizerKind k);
void to_json(nlohmann::json& j, ScheduleKind k);
void to_json(nlohmann::json& j, ExpertCheckpoint k);
void to_json(nlohmann::json& j, NanPolicy k);
void to_json(nlohmann::json& j, ParallelNets k);
void from_json(const nlohmann::json& j, MethodKind& k);
void from_json(const nlohmann::json& j, OptimizerKind& k);
void from_json(const nlohmann::json& j, ScheduleKind& k);
void from_json(const nlohmann::json& j, ExpertCheckpoint& k);
void from_json(const nlohmann::json& j, NanPolicy& k);
void from_json(const nlohmann::json& j, ParallelNets& k);

struct OptimConfig {
  OptimizerKind name = OptimizerKind::sgd;  // sgd (momentum, nesterov) | adam
  double lr = 0.1;
  double momentum = 0.9;
  bool nesterov = true;
  double weight_decay = 4e-4;
  double beta1 = 0.9, beta2 = 0.999;
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("name", s.name), v("lr", s.lr), v("momentum", s.momentum), v("nesterov", s.nesterov),
        v("weight_decay", s.weight_decay), v("beta1", s.beta1), v("beta2", s.beta2);
  }
};

struct ScheduleConfig {
  ScheduleKind kind = ScheduleKind::step;
  int warmup_epochs = 5;
  std::vector<int> steps = {35, 55};
  double gamma = 0.1;
  double decay_start = 0.6;
  double min_factor = 1e-3;
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("kind", s.kind), v("warmup_epochs", s.warmup_epochs), v("steps", s.steps), v("gamma", s.gamma),
        v("decay_start", s.decay_start), v("min_factor", s.min_factor);
  }
};

struct DataConfig {
  data::Feeder feeder = data::Feeder::ntu;  // ntu (CTR-GCN NTU feeder) | ucla (CTR-GCN NW-UCLA feeder)
  int window = 64;
  double p_min = 0.5, p_max = 1.0, test_p = 0.95;
  int min_crop = 64;
  bool random_rot = true;
  double rot_theta = 0.3;
  int repeat = 1;              // visits of each training sample per epoch (NW-UCLA recipe: 5)
  bool shuffle = true;         // shuffle the training order each epoch (the official MoE loader: false)
  int prefetch = 2;
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("feeder", s.feeder), v("window", s.window), v("p_min", s.p_min), v("p_max", s.p_max), v("test_p", s.test_p),
        v("min_crop", s.min_crop), v("random_rot", s.random_rot), v("rot_theta", s.rot_theta), v("repeat", s.repeat),
        v("shuffle", s.shuffle), v("prefetch", s.prefetch);
  }
};

// Co-teaching's forget rate tau (and the selector's keep = 1 - tau). JSON: a number in [0, 1);
// -1 or "true" = the label file's recorded noise ratio (as the official code, which is told the
// truth); estimated, never from the true labels: "confident" = confident learning on the
// networks' predictions after the warm-up epochs (train/select/noise_rate.h); "knn" = the kNN
// estimate in the label-free embedding of train.init_from's encoder, before the first step
// (train/pretrain/knn_forget_rate.h); "auto" = "knn" when train.init_from is set, else "confident".
struct ForgetRate {
  enum class Kind { true_ratio, given, estimate, confident, knn };  // estimate = "auto"
  Kind kind = Kind::true_ratio;
  double value = -1;  // kind == given
  // estimated from the networks after the warm-up (an "auto" still unresolved counts)
  bool is_auto() const { return kind == Kind::estimate || kind == Kind::confident; }
  bool is_given() const { return kind == Kind::given; }
  bool operator==(const ForgetRate& o) const { return kind == o.kind && (kind != Kind::given || value == o.value); }
  // a number, "true", "auto", "confident" or "knn"; ConfigError otherwise
  static ForgetRate parse(const std::string& s);
};
void to_json(nlohmann::json& j, const ForgetRate& f);
void from_json(const nlohmann::json& j, ForgetRate& f);

struct MethodConfig {
  MethodKind name = MethodKind::ce;
  ForgetRate forget_rate;      // co-teaching tau (see ForgetRate)
  int num_gradual = 10;        // T_k
  int warmup_epochs = 0;       // co-teaching: epochs on every sample (forget rate 0) before the ramp
  double exponent = 1.0;       // c
  // co-teaching: the small-loss rule within G interleaved groups of each batch (rows g, g+G, ...),
  // each keeping its own int((1 - R(T)) * B/G): what G processes with batch B/G each do (the
  // per-process rule), so one process can reproduce a G-process run. 1: the whole batch.
  int small_loss_groups = 1;
  // co-teaching: rank each batch by CE + log p_bar(y) instead of CE, p_bar the network's mean
  // softmax over the batch (its group): the label's probability relative to what the network
  // predicts on average, so a near-chance network that favours a class does not keep only the
  // samples labelled with it (default false: the reference's plain small-loss rank)
  bool small_loss_debias = false;
  // co-teaching: also rank by the given label's support in a label-free embedding: rank +
  // knn_weight * -log((a k + 1) / (k + C)), a the sample's kNN label agreement (the share of its
  // knn_k nearest neighbours carrying its label; small_loss_knn: a .npy of one float per
  // training-split row, `eval --knn --agreement-out` or a pipeline run's knn/agreement_<m>.npy).
  // Both terms are negative log-likelihoods of the label: the network's and the neighbours'.
  std::string small_loss_knn;
  double knn_weight = 1.0;
  int knn_k = 20;
  // forget_rate "knn" / "auto" with an encoder: which kNN estimate becomes the rate
  // ("cooccurrence" or "dawid-skene"; pretrain/encoder_eval.h)
  std::string knn_estimator = "cooccurrence";
  double lr_u = 1.0, lr_v = 10.0, sop_balance = 0.0, sop_consistency = 0.0;  // SOP
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("name", s.name), v("forget_rate", s.forget_rate), v("num_gradual", s.num_gradual),
        v("warmup_epochs", s.warmup_epochs), v("exponent", s.exponent), v("small_loss_groups", s.small_loss_groups),
        v("small_loss_debias", s.small_loss_debias), v("small_loss_knn", s.small_loss_knn),
        v("knn_weight", s.knn_weight), v("knn_k", s.knn_k), v("knn_estimator", s.knn_estimator),
        v("lr_u", s.lr_u), v("lr_v", s.lr_v),
        v("sop_balance", s.sop_balance), v("sop_consistency", s.sop_consistency);
  }
};

struct ModelConfig {
  models::Backbone backbone = models::Backbone::ctrgcn;
  int base_channels = 64;
  double dropout = 0.0;
  int hdgcn_com = 0;
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("backbone", s.backbone), v("base_channels", s.base_channels), v("dropout", s.dropout), v("hdgcn_com", s.hdgcn_com);
  }
};

struct TrainConfig {
  std::string description;      // free text, for the reader of a config file
  std::string name = "train";
  std::string dataset;          // dataset folder
  std::string labels;           // noisy label name (labels/<name>.npy); empty = clean labels
  data::Modality modality = data::Modality::joint;
  std::string out = "runs";     // runs directory; the run lives in <out>/<name>
  int epochs = 65;
  int batch_size = 64;
  int test_batch_size = 64;
  double val_fraction = 0.05;   // held out from the (noisy) training data for model selection
  std::uint64_t seed = 1;
  std::string device = "cpu";
  int threads = 0;
  bool report_test_best = false;  // evaluate test every epoch and report the test-best epoch
  int checkpoint_every_steps = 0; // mid-epoch checkpoints (0 = once per epoch)
  int log_every_steps = 0;        // plain progress lines when not on a TTY (0 = ~10 per epoch)
  ExpertCheckpoint expert_checkpoint = ExpertCheckpoint::best_val;
  NanPolicy nan_policy = NanPolicy::stop;  // --nan-policy stop|skip-batch
  ParallelNets parallel_nets = ParallelNets::auto_;  // --parallel-nets auto|on|off (speed only)
  // --precision fp32|bf16|fp16: the forward passes' precision (models/autocast.h). Absent = fp32,
  // and fp32 is stored as absent (merge_json), so an fp32 run's config.json is what it was before
  // the key existed (stage identities, and binaries from before it, read it unchanged).
  std::optional<Precision> precision;
  Precision precision_value() const { return precision.value_or(Precision::fp32); }
  // --recompute: activation recomputation per TCN-GCN unit while training (models/recompute.h):
  // the same numbers, less memory, one more forward pass. Absent = off, and off is stored as
  // absent (as precision), so existing config.json files and stage identities read unchanged.
  std::optional<bool> recompute;
  OptimConfig optim;
  ScheduleConfig schedule;
  DataConfig data;
  MethodConfig method;
  ModelConfig model;
  // A pretrained backbone (encoder.pt of `pretrain`, or any classifier checkpoint) loaded into
  // every network the method builds, the classifier head left at its fresh initialisation
  // (models/encoder_io.h); empty = no warm start. Refused when backbone, width, channels, joints,
  // persons or modality differ.
  std::string init_from;
  std::optional<PretrainConfig> pretrain;  // method moco: the pretraining recipe (absent: its defaults)
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("description", s.description), v("name", s.name), v("dataset", s.dataset), v("labels", s.labels),
        v("modality", s.modality), v("out", s.out), v("epochs", s.epochs), v("batch_size", s.batch_size),
        v("test_batch_size", s.test_batch_size), v("val_fraction", s.val_fraction), v("seed", s.seed),
        v("device", s.device), v("threads", s.threads), v("report_test_best", s.report_test_best),
        v("checkpoint_every_steps", s.checkpoint_every_steps), v("log_every_steps", s.log_every_steps),
        v("expert_checkpoint", s.expert_checkpoint), v("nan_policy", s.nan_policy), v("parallel_nets", s.parallel_nets),
        v("precision", s.precision), v("recompute", s.recompute), v("optim", s.optim), v("schedule", s.schedule),
        v("data", s.data),
        v("method", s.method), v("model", s.model), v("init_from", s.init_from), v("pretrain", s.pretrain);
  }

  void validate() const;  // throws ConfigError
  nlohmann::json to_json() const;
  // Applies the keys present in j onto *this (unknown keys are ConfigErrors naming them).
  void merge_json(const nlohmann::json& j, const std::string& what);
};

}  // namespace ne::train
