#pragma once
// The CM-MoE stage's own outputs, as observers of its Trainer: the stage's identity file
// (moe_config.json, written when the run starts) and the gate's weights on the test split with
// the MoE's fields of result.json (when it finishes, from the exported expert.pt).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/per_modality.h"
#include "models/moe.h"
#include "train/engine/observer.h"
#include "train/methods/moe.h"

namespace ne::train {

// The mean gate weight of each expert over a loader's samples, and per true class (a class
// without samples: zeros). The loader carries the experts' modalities in the gate's order.
struct GateWeights {
  data::PerModality<double> mean;
  std::vector<data::PerModality<double>> per_class;
  // {"joint": .., "bone": .., "motion": .., "per_class": [{"class": c, "joint": .., ...}, ...]}
  nlohmann::json to_json() const;
};
GateWeights gate_weights(models::MoE& moe, data::Loader& loader, int num_classes, torch::Device device);

// Writes <run dir>/<file> = identity when the run starts (fresh or resumed), after the Trainer
// holds the run directory's lock and has written config.json.
class IdentityFileWriter : public TrainObserver {
 public:
  IdentityFileWriter(std::string file, nlohmann::json identity) : file_(std::move(file)), identity_(std::move(identity)) {}
  void on_start(const TrainContext& ctx, int first_epoch) override;

 private:
  std::string file_;
  nlohmann::json identity_;
};

// After the last epoch (expert.pt exported): result.json's gate_weights_test (gate_weights of
// expert.pt on the test split), method, clean_set_size, experts_frozen and fuse.
class GateWeightsReport : public TrainObserver {
 public:
  GateWeightsReport(const MoeConfig& mc, std::size_t clean_size) : mc_(mc), clean_size_(clean_size) {}
  void on_finish(const TrainContext& ctx, nlohmann::json& result) override;

 private:
  MoeConfig mc_;
  std::size_t clean_size_;
};

}  // namespace ne::train
