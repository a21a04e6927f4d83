#include "train/config.h"

#include "common/config_fields.h"
#include "common/error.h"

#include <fmt/ranges.h>

namespace ne::config {
template <>
struct EnumNames<train::MethodKind> {
  static constexpr const char* what = "method";
  static constexpr std::pair<train::MethodKind, const char*> all[] = {
      {train::MethodKind::ce, "ce"}, {train::MethodKind::coteach, "coteach"}, {train::MethodKind::sop, "sop"},
      {train::MethodKind::moco, "moco"}};
};
template <>
struct EnumNames<train::OptimizerKind> {
  static constexpr const char* what = "optimizer";
  static constexpr std::pair<train::OptimizerKind, const char*> all[] = {{train::OptimizerKind::sgd, "sgd"},
                                                                        {train::OptimizerKind::adam, "adam"}};
};
template <>
struct EnumNames<train::ScheduleKind> {
  static constexpr const char* what = "schedule kind";
  static constexpr std::pair<train::ScheduleKind, const char*> all[] = {{train::ScheduleKind::step, "step"},
                                                                       {train::ScheduleKind::cosine, "cosine"},
                                                                       {train::ScheduleKind::coteach, "coteach"},
                                                                       {train::ScheduleKind::constant, "constant"}};
};
template <>
struct EnumNames<train::ExpertCheckpoint> {
  static constexpr const char* what = "expert_checkpoint";
  static constexpr std::pair<train::ExpertCheckpoint, const char*> all[] = {
      {train::ExpertCheckpoint::best_val, "best-val"}, {train::ExpertCheckpoint::last, "last"}};
};
template <>
struct EnumNames<train::NanPolicy> {
  static constexpr const char* what = "nan_policy";
  static constexpr std::pair<train::NanPolicy, const char*> all[] = {{train::NanPolicy::stop, "stop"},
                                                                    {train::NanPolicy::skip_batch, "skip-batch"}};
};
template <>
struct EnumNames<train::ParallelNets> {
  static constexpr const char* what = "parallel_nets";
  static constexpr std::pair<train::ParallelNets, const char*> all[] = {
      {train::ParallelNets::auto_, "auto"}, {train::ParallelNets::on, "on"}, {train::ParallelNets::off, "off"}};
};
}  // namespace ne::config

namespace ne {
void to_json(nlohmann::json& j, Precision p) { j = precision_name(p); }
void from_json(const nlohmann::json& j, Precision& p) { p = parse_precision(j.get<std::string>()); }
}  // namespace ne

namespace ne::train {

std::string to_string(MethodKind k) { return config::enum_name(k); }
std::string to_string(OptimizerKind k) { return config::enum_name(k); }
std::string to_string(ScheduleKind k) { return config::enum_name(k); }
std::string to_string(ExpertCheckpoint k) { return config::enum_name(k); }
std::string to_string(NanPolicy k) { return config::enum_name(k); }
std::string to_string(ParallelNets k) { return config::enum_name(k); }
MethodKind parse_method_kind(const std::string& s) { return config::enum_parse<MethodKind>(s); }
OptimizerKind parse_optimizer_kind(const std::string& s) { return config::enum_parse<OptimizerKind>(s); }
ScheduleKind parse_schedule_kind(const std::string& s) { return config::enum_parse<ScheduleKind>(s); }
ExpertCheckpoint parse_expert_checkpoint(const std::string& s) { return config::enum_parse<ExpertCheckpoint>(s); }
NanPolicy parse_nan_policy(const std::string& s) { return config::enum_parse<NanPolicy>(s); }
ParallelNets parse_parallel_nets(const std::string& s) { return config::enum_parse<ParallelNets>(s); }
void to_json(nlohmann::json& j, MethodKind k) { j = config::enum_name(k); }
void to_json(nlohmann::json& j, OptimizerKind k) { j = config::enum_name(k); }
void to_json(nlohmann::json& j, ScheduleKind k) { j = config::enum_name(k); }
void to_json(nlohmann::json& j, ExpertCheckpoint k) { j = config::enum_name(k); }
void to_json(nlohmann::json& j, NanPolicy k) { j = config::enum_name(k); }
void to_json(nlohmann::json& j, ParallelNets k) { j = config::enum_name(k); }
void from_json(const nlohmann::json& j, MethodKind& k) { k = config::enum_parse<MethodKind>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, OptimizerKind& k) { k = config::enum_parse<OptimizerKind>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, ScheduleKind& k) { k = config::enum_parse<ScheduleKind>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, ExpertCheckpoint& k) { k = config::enum_parse<ExpertCheckpoint>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, NanPolicy& k) { k = config::enum_parse<NanPolicy>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, ParallelNets& k) { k = config::enum_parse<ParallelNets>(j.get<std::string>()); }

ForgetRate ForgetRate::parse(const std::string& s) {
  if (s == "auto") return {Kind::estimate, -1};
  if (s == "confident") return {Kind::confident, -1};
  if (s == "knn") return {Kind::knn, -1};
  if (s == "true") return {Kind::true_ratio, -1};
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  NE_CHECK(used == s.size() && !s.empty(), ConfigError, "forget rate must be a number in [0, 1), \"true\", \"auto\", \"confident\" or \"knn\", got '{}'", s);
  return v < 0 ? ForgetRate{} : ForgetRate{Kind::given, v};
}

void to_json(nlohmann::json& j, const ForgetRate& f) {
  if (f.kind == ForgetRate::Kind::estimate)
    j = "auto";
  else if (f.kind == ForgetRate::Kind::confident)
    j = "confident";
  else if (f.kind == ForgetRate::Kind::knn)
    j = "knn";
  else
    j = f.kind == ForgetRate::Kind::given ? f.value : -1.0;
}

void from_json(const nlohmann::json& j, ForgetRate& f) {
  if (j.is_string()) {
    f = ForgetRate::parse(j.get<std::string>());
  } else {
    const double v = j.get<double>();
    f = v < 0 ? ForgetRate{} : ForgetRate{ForgetRate::Kind::given, v};
  }
}

void TrainConfig::validate() const {
  NE_CHECK(!dataset.empty(), ConfigError, "no dataset given (--dataset or \"dataset\" in the config)");
  NE_CHECK(epochs >= 1, ConfigError, "epochs must be >= 1");
  NE_CHECK(batch_size >= 1 && test_batch_size >= 1, ConfigError, "batch sizes must be >= 1");
  NE_CHECK(val_fraction >= 0 && val_fraction < 0.5, ConfigError, "val_fraction must be in [0, 0.5)");
  NE_CHECK(optim.lr > 0, ConfigError, "optim.lr must be > 0");
  NE_CHECK(data.window >= 2 && data.repeat >= 1, ConfigError, "data.window must be >= 2 and data.repeat >= 1");
  NE_CHECK(!method.forget_rate.is_given() || method.forget_rate.value < 1.0, ConfigError,
           "method.forget_rate must be in [0, 1), got {}", method.forget_rate.value);
  NE_CHECK(method.forget_rate.kind != ForgetRate::Kind::knn, ConfigError,
           "method.forget_rate \"knn\" is resolved before training (noiseerasar train with train.init_from, or run "
           "with a \"pretrain\" section); it reached the trainer unresolved");
  NE_CHECK(!(method.forget_rate.is_auto() && method.name == MethodKind::coteach && method.warmup_epochs < 1), ConfigError,
           "method.forget_rate \"auto\" estimates the noise rate after the warm-up: set method.warmup_epochs >= 1 "
           "(--warmup-epochs)");
  if (method.name == MethodKind::moco) {
    // the hold-out is stratified by the labels: with one, the samples pretrained on would depend on them
    NE_CHECK(val_fraction == 0, ConfigError,
             "method moco (label-free pretraining) needs val_fraction 0, got {} (the validation hold-out is drawn "
             "per label, so the training set would depend on the labels; the kNN readout uses the test split)",
             val_fraction);
    NE_CHECK(init_from.empty(), ConfigError, "method moco: init_from is for the methods that train a classifier");
    pretrain.value_or(PretrainConfig{}).validate();
  }
  NE_CHECK(method.num_gradual >= 1, ConfigError, "num_gradual must be >= 1");
  NE_CHECK(method.small_loss_groups >= 1 && batch_size % method.small_loss_groups == 0, ConfigError,
           "method.small_loss_groups must be >= 1 and divide the batch size {}, got {}", batch_size,
           method.small_loss_groups);
  NE_CHECK(method.warmup_epochs >= 0, ConfigError, "method.warmup_epochs must be >= 0");
  NE_CHECK(device == "cpu" || device.rfind("cuda", 0) == 0, ConfigError, "device must be cpu or cuda[:i], got '{}'", device);
  NE_CHECK(precision_value() != Precision::fp16 || device.rfind("cuda", 0) == 0, ConfigError,
           "precision fp16 is for CUDA devices only (device is '{}'); on the CPU use bf16 or fp32", device);
  NE_CHECK(schedule.warmup_epochs >= 0, ConfigError, "schedule.warmup_epochs must be >= 0, got {}", schedule.warmup_epochs);
  NE_CHECK(schedule.gamma > 0 && schedule.gamma <= 1, ConfigError, "schedule.gamma must be in (0, 1], got {}", schedule.gamma);
  if (schedule.kind == ScheduleKind::step)  // (steps >= epochs never fire: the Trainer warns about them)
    for (std::size_t i = 0; i < schedule.steps.size(); ++i)
      NE_CHECK(schedule.steps[i] >= 1 && (i == 0 || schedule.steps[i] > schedule.steps[i - 1]), ConfigError,
               "schedule.steps must be positive and increasing (epochs after which the lr drops), got {}",
               fmt::join(schedule.steps, ", "));
}

nlohmann::json TrainConfig::to_json() const { return config::section_to_json(*this); }

void TrainConfig::merge_json(const nlohmann::json& j, const std::string& what) {
  config::merge_section(*this, j, what);
  if (precision == Precision::fp32) precision.reset();  // fp32 is stored as absent (config.h)
  if (recompute == false) recompute.reset();             // so is recompute off
}

}  // namespace ne::train
