#pragma once
// The MoE fine-tuner (the design card's name for the CM-MoE stage): the Trainer with the MoE
// method (methods/moe.h: the experts, frozen by default, moe.unfreeze_experts trains them too) on
// the Selector's clean subset with the noisy labels, and the stage's own outputs as observers
// (moe_report.h): moe_config.json when it starts, the gate weights per modality and per class on
// the test set in result.json when it finishes.
#include <optional>

#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "train/engine/device.h"
#include "train/methods/moe.h"

namespace ne::train {

// The reference recipe (moe.yaml): SGD Nesterov, lr 0.01, wd 5e-4, 10 epochs, batch 32.
TrainConfig moe_defaults(TrainConfig base);
// What makes two MoE stages the same: the training config and the MoE options (not the expert
// paths, which are wiring; a pipeline compares the experts' times instead). MoeFineTuner writes
// it to <run dir>/moe_config.json when its run starts (IdentityFileWriter).
nlohmann::json moe_identity(const TrainConfig& cfg, const MoeConfig& mc);
// A stored moe_config.json with the keys it lacks set to today's defaults (see Stage::complete).
nlohmann::json complete_moe_identity(const nlohmann::json& stored);
class MoeFineTuner {
 public:
  // The values the pipeline's moe.forget_residual / moe.correct_residual set for this run: not part
  // of the identity (mc's flags are; the values follow from the stage's inputs)
  struct Residual {
    std::optional<double> forget_rate;       // the method's forget rate
    std::optional<double> noise_correction;  // the method's forward-correction rate
  };
  MoeFineTuner(TrainConfig cfg, MoeConfig mc, std::vector<std::int64_t> clean, Residual residual = {})
      : cfg_(std::move(cfg)), mc_(std::move(mc)), clean_(std::move(clean)), residual_(residual) {}
  TrainOutcome run(const RunOptions& ro);

 private:
  // The MoE method over mc_'s experts (their logits cached on the clean set with cache_experts),
  // batches of their modalities, the clean subset; the cache scored in proc's processes.
  TrainSetup setup(const ProcessContext& proc) const;
  TrainConfig cfg_;
  MoeConfig mc_;
  std::vector<std::int64_t> clean_;
  Residual residual_;
};

}  // namespace ne::train
