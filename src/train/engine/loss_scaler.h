#pragma once
// fp16 training's dynamic loss scale (the schedule of PyTorch's GradScaler): the loss is multiplied
// by scale() before backward and the gradients divided by it after, so that small gradients do not
// flush to zero in fp16; a step whose unscaled gradients are not finite (an fp16 overflow) changes
// no weight and multiplies the scale by backoff_factor, and growth_interval finite steps in a row
// multiply it by growth_factor. The defaults are powers of two, so scaling and unscaling are exact:
// an fp32 step with the scaler equals one without, bit for bit. Method::backward_and_step applies
// it (method.h); the Trainer makes one for precision fp16 and keeps its state in state.pt.
// Torch-free.
#include <cstdint>

#include <nlohmann/json_fwd.hpp>

namespace ne::train {

class LossScaler {
 public:
  struct Options {
    double init_scale = 65536.0;  // 2^16, GradScaler's default
    double growth_factor = 2.0;
    double backoff_factor = 0.5;
    int growth_interval = 2000;
  };
  LossScaler() : LossScaler(Options{}) {}
  explicit LossScaler(Options o);  // ConfigError on factors or an interval that cannot work

  double scale() const { return scale_; }
  // After a step's unscaled gradients were checked: found_inf backs the scale off and restarts the
  // count of good steps; the growth_interval-th good step in a row grows it.
  void update(bool found_inf);
  std::int64_t overflow_steps() const { return overflows_; }  // steps skipped since begin_epoch()
  void begin_epoch() { overflows_ = 0; }

  nlohmann::json state() const;        // scale, good steps in a row, this epoch's overflows
  void load(const nlohmann::json& j);  // CheckpointError naming what is wrong

 private:
  Options o_;
  double scale_;
  int good_steps_ = 0;
  std::int64_t overflows_ = 0;
};

}  // namespace ne::train
