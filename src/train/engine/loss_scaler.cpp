#include "train/engine/loss_scaler.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "common/error.h"

namespace ne::train {

LossScaler::LossScaler(Options o) : o_(o), scale_(o.init_scale) {
  NE_CHECK(std::isfinite(o.init_scale) && o.init_scale > 0, ConfigError, "loss scaler: init_scale {} must be > 0",
           o.init_scale);
  NE_CHECK(o.growth_factor > 1 && std::isfinite(o.growth_factor), ConfigError,
           "loss scaler: growth_factor {} must be > 1", o.growth_factor);
  NE_CHECK(o.backoff_factor > 0 && o.backoff_factor < 1, ConfigError, "loss scaler: backoff_factor {} must be in (0, 1)",
           o.backoff_factor);
  NE_CHECK(o.growth_interval >= 1, ConfigError, "loss scaler: growth_interval {} must be >= 1", o.growth_interval);
}

void LossScaler::update(bool found_inf) {
  if (found_inf) {
    scale_ *= o_.backoff_factor;
    good_steps_ = 0;
    ++overflows_;
    return;
  }
  if (++good_steps_ < o_.growth_interval) return;
  const double grown = scale_ * o_.growth_factor;
  if (std::isfinite(grown)) scale_ = grown;  // as GradScaler: a scale that would overflow stays
  good_steps_ = 0;
}

nlohmann::json LossScaler::state() const {
  return {{"scale", scale_}, {"good_steps", good_steps_}, {"overflow_steps", overflows_}};
}

void LossScaler::load(const nlohmann::json& j) {
  NE_CHECK(j.is_object() && j.contains("scale") && j["scale"].is_number() && j.contains("good_steps") &&
               j["good_steps"].is_number_integer() && j.contains("overflow_steps") &&
               j["overflow_steps"].is_number_integer(),
           CheckpointError, "loss scaler state {}: expected scale, good_steps and overflow_steps", j.dump());
  const double s = j["scale"].get<double>();
  const int g = j["good_steps"].get<int>();
  NE_CHECK(std::isfinite(s) && s > 0 && g >= 0 && g < o_.growth_interval, CheckpointError,
           "loss scaler state {}: scale must be > 0 and good_steps in [0, {})", j.dump(), o_.growth_interval);
  scale_ = s;
  good_steps_ = g;
  overflows_ = j["overflow_steps"].get<std::int64_t>();
}

}  // namespace ne::train
