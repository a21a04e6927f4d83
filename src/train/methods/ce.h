#pragma once
// ce: one network, plain cross-entropy on the (noisy) training labels.
#include "train/methods/classifier.h"

namespace ne::train {

class CeMethod : public ClassifierMethod {
 public:
  CeMethod(const models::ModelSpec& spec, const TrainConfig& cfg, torch::Device d) : ClassifierMethod(spec, cfg, 1, d) {}
  std::string name() const override { return "ce"; }
  StepStats train_step(const data::Batch& b, int epoch) override;
};

}  // namespace ne::train
