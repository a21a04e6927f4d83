#include "train/config.h"

#include "common/error.h"
#include "common/json_util.h"

namespace ne::train {
namespace {

template <class T>
void take(const nlohmann::json& j, const char* key, T& dst, const std::string& what) {
  if (!j.contains(key)) return;
  try {
    dst = j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw ConfigError(fmt::format("{}: key '{}' has the wrong type ({})", what, key, j.at(key).dump()));
  }
}

}  // namespace

void TrainConfig::validate() const {
  NE_CHECK(!dataset.empty(), ConfigError, "no dataset given (--dataset or \"dataset\" in the config)");
  NE_CHECK(epochs >= 1, ConfigError, "epochs must be >= 1");
  NE_CHECK(expert_checkpoint == "best-val" || expert_checkpoint == "last", ConfigError,
           "expert_checkpoint must be best-val or last, got '{}'", expert_checkpoint);
  NE_CHECK(batch_size >= 1 && test_batch_size >= 1, ConfigError, "batch sizes must be >= 1");
  NE_CHECK(val_fraction >= 0 && val_fraction < 0.5, ConfigError, "val_fraction must be in [0, 0.5)");
  NE_CHECK(optim.name == "sgd" || optim.name == "adam", ConfigError, "optim.name must be sgd or adam, got '{}'", optim.name);
  NE_CHECK(optim.lr > 0, ConfigError, "optim.lr must be > 0");
  NE_CHECK(schedule.kind == "step" || schedule.kind == "cosine" || schedule.kind == "coteach" || schedule.kind == "constant",
           ConfigError, "schedule.kind must be step, cosine, coteach or constant, got '{}'", schedule.kind);
  NE_CHECK(data.feeder == "ntu" || data.feeder == "ucla", ConfigError, "data.feeder must be ntu or ucla, got '{}'",
           data.feeder);
  NE_CHECK(data.window >= 2 && data.repeat >= 1, ConfigError, "data.window must be >= 2 and data.repeat >= 1");
  NE_CHECK(method.name == "ce" || method.name == "coteach" || method.name == "sop", ConfigError,
           "method must be ce, coteach or sop, got '{}'", method.name);
  NE_CHECK(method.forget_rate < 1.0, ConfigError, "forget_rate must be < 1");
  NE_CHECK(method.num_gradual >= 1, ConfigError, "num_gradual must be >= 1");
  NE_CHECK(method.warmup_epochs >= 0, ConfigError, "method.warmup_epochs must be >= 0");
  NE_CHECK(device == "cpu" || device.rfind("cuda", 0) == 0, ConfigError, "device must be cpu or cuda[:i], got '{}'", device);
}

nlohmann::json TrainConfig::to_json() const {
  return {{"name", name},
          {"dataset", dataset},
          {"labels", labels},
          {"modality", modality},
          {"out", out},
          {"epochs", epochs},
          {"batch_size", batch_size},
          {"test_batch_size", test_batch_size},
          {"val_fraction", val_fraction},
          {"seed", seed},
          {"device", device},
          {"threads", threads},
          {"report_test_best", report_test_best},
          {"checkpoint_every_steps", checkpoint_every_steps},
          {"log_every_steps", log_every_steps},
          {"expert_checkpoint", expert_checkpoint},
          {"optim",
           {{"name", optim.name}, {"lr", optim.lr}, {"momentum", optim.momentum}, {"nesterov", optim.nesterov},
            {"weight_decay", optim.weight_decay}, {"beta1", optim.beta1}, {"beta2", optim.beta2}}},
          {"schedule",
           {{"kind", schedule.kind}, {"warmup_epochs", schedule.warmup_epochs}, {"steps", schedule.steps},
            {"gamma", schedule.gamma}, {"decay_start", schedule.decay_start}, {"min_factor", schedule.min_factor}}},
          {"data",
           {{"feeder", data.feeder}, {"window", data.window}, {"p_min", data.p_min}, {"p_max", data.p_max},
            {"test_p", data.test_p}, {"min_crop", data.min_crop}, {"random_rot", data.random_rot},
            {"rot_theta", data.rot_theta}, {"repeat", data.repeat}, {"shuffle", data.shuffle}, {"prefetch", data.prefetch}}},
          {"method",
           {{"name", method.name}, {"forget_rate", method.forget_rate}, {"num_gradual", method.num_gradual},
            {"warmup_epochs", method.warmup_epochs},
            {"exponent", method.exponent}, {"lr_u", method.lr_u}, {"lr_v", method.lr_v},
            {"sop_balance", method.sop_balance}, {"sop_consistency", method.sop_consistency}}},
          {"model",
           {{"backbone", model.backbone}, {"base_channels", model.base_channels}, {"dropout", model.dropout},
            {"hdgcn_com", model.hdgcn_com}}}};
}

void TrainConfig::merge_json(const nlohmann::json& j, const std::string& what) {
  json::check_keys(j, {"description", "name", "dataset", "labels", "modality", "out", "epochs", "batch_size", "test_batch_size",
                       "val_fraction", "seed", "device", "threads", "report_test_best", "checkpoint_every_steps",
                       "log_every_steps", "expert_checkpoint", "optim", "schedule", "data", "method", "model"},
                   what);
  take(j, "name", name, what);
  take(j, "dataset", dataset, what);
  take(j, "labels", labels, what);
  take(j, "modality", modality, what);
  take(j, "out", out, what);
  take(j, "epochs", epochs, what);
  take(j, "batch_size", batch_size, what);
  take(j, "test_batch_size", test_batch_size, what);
  take(j, "val_fraction", val_fraction, what);
  take(j, "seed", seed, what);
  take(j, "device", device, what);
  take(j, "threads", threads, what);
  take(j, "report_test_best", report_test_best, what);
  take(j, "checkpoint_every_steps", checkpoint_every_steps, what);
  take(j, "log_every_steps", log_every_steps, what);
  take(j, "expert_checkpoint", expert_checkpoint, what);
  if (j.contains("optim")) {
    const auto& o = j.at("optim");
    const std::string w = what + ": optim";
    json::check_keys(o, {"name", "lr", "momentum", "nesterov", "weight_decay", "beta1", "beta2"}, w);
    take(o, "name", optim.name, w);
    take(o, "lr", optim.lr, w);
    take(o, "momentum", optim.momentum, w);
    take(o, "nesterov", optim.nesterov, w);
    take(o, "weight_decay", optim.weight_decay, w);
    take(o, "beta1", optim.beta1, w);
    take(o, "beta2", optim.beta2, w);
  }
  if (j.contains("schedule")) {
    const auto& s = j.at("schedule");
    const std::string w = what + ": schedule";
    json::check_keys(s, {"kind", "warmup_epochs", "steps", "gamma", "decay_start", "min_factor"}, w);
    take(s, "kind", schedule.kind, w);
    take(s, "warmup_epochs", schedule.warmup_epochs, w);
    take(s, "steps", schedule.steps, w);
    take(s, "gamma", schedule.gamma, w);
    take(s, "decay_start", schedule.decay_start, w);
    take(s, "min_factor", schedule.min_factor, w);
  }
  if (j.contains("data")) {
    const auto& d = j.at("data");
    const std::string w = what + ": data";
    json::check_keys(d, {"feeder", "window", "p_min", "p_max", "test_p", "min_crop", "random_rot", "rot_theta", "repeat",
                         "shuffle", "prefetch"},
                     w);
    take(d, "feeder", data.feeder, w);
    take(d, "window", data.window, w);
    take(d, "shuffle", data.shuffle, w);
    take(d, "p_min", data.p_min, w);
    take(d, "p_max", data.p_max, w);
    take(d, "test_p", data.test_p, w);
    take(d, "min_crop", data.min_crop, w);
    take(d, "random_rot", data.random_rot, w);
    take(d, "rot_theta", data.rot_theta, w);
    take(d, "repeat", data.repeat, w);
    take(d, "prefetch", data.prefetch, w);
  }
  if (j.contains("method")) {
    const auto& m = j.at("method");
    const std::string w = what + ": method";
    json::check_keys(m, {"name", "forget_rate", "num_gradual", "warmup_epochs", "exponent", "lr_u", "lr_v", "sop_balance",
                         "sop_consistency"},
                     w);
    take(m, "name", method.name, w);
    take(m, "forget_rate", method.forget_rate, w);
    take(m, "num_gradual", method.num_gradual, w);
    take(m, "warmup_epochs", method.warmup_epochs, w);
    take(m, "exponent", method.exponent, w);
    take(m, "lr_u", method.lr_u, w);
    take(m, "lr_v", method.lr_v, w);
    take(m, "sop_balance", method.sop_balance, w);
    take(m, "sop_consistency", method.sop_consistency, w);
  }
  if (j.contains("model")) {
    const auto& m = j.at("model");
    const std::string w = what + ": model";
    json::check_keys(m, {"backbone", "base_channels", "dropout", "hdgcn_com"}, w);
    take(m, "backbone", model.backbone, w);
    take(m, "base_channels", model.base_channels, w);
    take(m, "dropout", model.dropout, w);
    take(m, "hdgcn_com", model.hdgcn_com, w);
  }
}

}  // namespace ne::train
