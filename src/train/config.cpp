#include "train/config.h"

#include <type_traits>

#include "common/error.h"
#include "common/json_util.h"

namespace ne::train {
namespace {

template <class E>
struct EnumNames;
template <>
struct EnumNames<MethodKind> {
  static constexpr const char* what = "method";
  static constexpr std::pair<MethodKind, const char*> all[] = {
      {MethodKind::ce, "ce"}, {MethodKind::coteach, "coteach"}, {MethodKind::sop, "sop"}};
};
template <>
struct EnumNames<OptimizerKind> {
  static constexpr const char* what = "optimizer";
  static constexpr std::pair<OptimizerKind, const char*> all[] = {{OptimizerKind::sgd, "sgd"}, {OptimizerKind::adam, "adam"}};
};
template <>
struct EnumNames<ScheduleKind> {
  static constexpr const char* what = "schedule kind";
  static constexpr std::pair<ScheduleKind, const char*> all[] = {{ScheduleKind::step, "step"},
                                                                 {ScheduleKind::cosine, "cosine"},
                                                                 {ScheduleKind::coteach, "coteach"},
                                                                 {ScheduleKind::constant, "constant"}};
};
template <>
struct EnumNames<ExpertCheckpoint> {
  static constexpr const char* what = "expert_checkpoint";
  static constexpr std::pair<ExpertCheckpoint, const char*> all[] = {{ExpertCheckpoint::best_val, "best-val"},
                                                                     {ExpertCheckpoint::last, "last"}};
};

template <class E>
std::string name_of(E e) {
  for (auto& [v, n] : EnumNames<E>::all)
    if (v == e) return n;
  return "?";
}

template <class E>
E parse_enum(const std::string& s) {
  std::string valid;
  for (auto& [v, n] : EnumNames<E>::all) {
    if (s == n) return v;
    valid += (valid.empty() ? "" : ", ") + std::string(n);
  }
  throw ConfigError(fmt::format("unknown {} '{}' (valid: {})", EnumNames<E>::what, s, valid));
}

// A struct with a `fields` list is a config section (a nested JSON object).
struct AnyField {
  template <class U>
  void operator()(const char*, U&) const {}
};
template <class T, class = void>
struct is_section : std::false_type {};
template <class T>
struct is_section<T, std::void_t<decltype(T::fields(std::declval<T&>(), AnyField{}))>> : std::true_type {};

struct KeyList {
  std::vector<std::string>& keys;
  template <class U>
  void operator()(const char* k, U&) const {
    keys.emplace_back(k);
  }
};

template <class T>
std::vector<std::string> keys_of() {
  std::vector<std::string> keys;
  T probe;
  T::fields(probe, KeyList{keys});
  return keys;
}

struct ToJson {
  nlohmann::json& j;
  template <class T>
  void operator()(const char* key, const T& x) const {
    if constexpr (is_section<T>::value) {
      nlohmann::json sub = nlohmann::json::object();
      T::fields(x, ToJson{sub});
      j[key] = sub;
    } else {
      j[key] = x;
    }
  }
};

struct Merge {
  const nlohmann::json& j;
  const std::string& what;
  template <class T>
  void operator()(const char* key, T& x) const {
    if (!j.contains(key)) return;
    const auto& v = j.at(key);
    if constexpr (is_section<T>::value) {
      const std::string w = what + ": " + key;
      json::check_keys(v, keys_of<T>(), w);
      T::fields(x, Merge{v, w});
    } else {
      try {
        x = v.get<T>();
      } catch (const nlohmann::json::exception&) {
        throw ConfigError(fmt::format("{}: key '{}' has the wrong type ({})", what, key, v.dump()));
      } catch (const ConfigError& e) {
        throw ConfigError(fmt::format("{}: key '{}': {}", what, key, e.what()));
      }
    }
  }
};

}  // namespace

std::string to_string(MethodKind k) { return name_of(k); }
std::string to_string(OptimizerKind k) { return name_of(k); }
std::string to_string(ScheduleKind k) { return name_of(k); }
std::string to_string(ExpertCheckpoint k) { return name_of(k); }
MethodKind parse_method_kind(const std::string& s) { return parse_enum<MethodKind>(s); }
OptimizerKind parse_optimizer_kind(const std::string& s) { return parse_enum<OptimizerKind>(s); }
ScheduleKind parse_schedule_kind(const std::string& s) { return parse_enum<ScheduleKind>(s); }
ExpertCheckpoint parse_expert_checkpoint(const std::string& s) { return parse_enum<ExpertCheckpoint>(s); }
void to_json(nlohmann::json& j, MethodKind k) { j = name_of(k); }
void to_json(nlohmann::json& j, OptimizerKind k) { j = name_of(k); }
void to_json(nlohmann::json& j, ScheduleKind k) { j = name_of(k); }
void to_json(nlohmann::json& j, ExpertCheckpoint k) { j = name_of(k); }
void from_json(const nlohmann::json& j, MethodKind& k) { k = parse_enum<MethodKind>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, OptimizerKind& k) { k = parse_enum<OptimizerKind>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, ScheduleKind& k) { k = parse_enum<ScheduleKind>(j.get<std::string>()); }
void from_json(const nlohmann::json& j, ExpertCheckpoint& k) { k = parse_enum<ExpertCheckpoint>(j.get<std::string>()); }

void TrainConfig::validate() const {
  NE_CHECK(!dataset.empty(), ConfigError, "no dataset given (--dataset or \"dataset\" in the config)");
  NE_CHECK(epochs >= 1, ConfigError, "epochs must be >= 1");
  NE_CHECK(batch_size >= 1 && test_batch_size >= 1, ConfigError, "batch sizes must be >= 1");
  NE_CHECK(val_fraction >= 0 && val_fraction < 0.5, ConfigError, "val_fraction must be in [0, 0.5)");
  NE_CHECK(optim.lr > 0, ConfigError, "optim.lr must be > 0");
  NE_CHECK(data.feeder == "ntu" || data.feeder == "ucla", ConfigError, "data.feeder must be ntu or ucla, got '{}'",
           data.feeder);
  NE_CHECK(data.window >= 2 && data.repeat >= 1, ConfigError, "data.window must be >= 2 and data.repeat >= 1");
  NE_CHECK(method.forget_rate < 1.0, ConfigError, "forget_rate must be < 1");
  NE_CHECK(method.num_gradual >= 1, ConfigError, "num_gradual must be >= 1");
  NE_CHECK(method.warmup_epochs >= 0, ConfigError, "method.warmup_epochs must be >= 0");
  NE_CHECK(device == "cpu" || device.rfind("cuda", 0) == 0, ConfigError, "device must be cpu or cuda[:i], got '{}'", device);
}

nlohmann::json TrainConfig::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  fields(*this, ToJson{j});
  return j;
}

void TrainConfig::merge_json(const nlohmann::json& j, const std::string& what) {
  json::check_keys(j, keys_of<TrainConfig>(), what);
  fields(*this, Merge{j, what});
}

}  // namespace ne::train
