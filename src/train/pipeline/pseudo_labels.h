#pragma once
// Pseudo-labels for the samples the global selection rejected (the semi-supervised round,
// PipelineConfig::semi): the trained CM-MoE scores every training sample (eval mode, no
// augmentation, the test-time crop), and a rejected sample whose softmax top probability is at
// least `threshold` takes the MoE's class as its label. The clean set keeps its given labels; the
// rest (rejected, unconfident) are left out. Why a threshold and not every rejected sample: the
// rejected set is where the given labels are wrong most often, and there the MoE's guess is right
// about as often as its confidence says (pseudo_report.json measures it against the truth).
#include <cstdint>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "train/config.h"
#include "train/engine/process_context.h"

namespace ne::train {

inline constexpr std::int64_t kNoPseudoLabel = -1;

// Per training-split position: the given label on the clean set, the top class where a rejected
// sample's top probability (probs: N x C, rows softmax) is >= threshold, else kNoPseudoLabel.
// refurbish: a clean sample whose top probability is >= threshold takes the top class too (the
// selection keeps some wrong labels; this corrects those the MoE is sure of).
std::vector<std::int64_t> pseudo_labels(const std::vector<float>& probs, std::int64_t num_classes,
                                        const std::vector<std::int64_t>& given, const std::vector<std::int64_t>& clean,
                                        double threshold, bool refurbish = false);

// The labels and positions a semi-supervised stage trains on: labels = pseudo where set, else
// given (those rows are outside `positions` anyway); positions = where pseudo is set, ascending.
struct PseudoTraining {
  std::vector<std::int64_t> labels, positions;
};
PseudoTraining pseudo_training(const std::vector<std::int64_t>& pseudo, const std::vector<std::int64_t>& given);

// How many samples each part holds and how often its labels are right ({"clean", "pseudo", "left_out"}:
// size, label precision against `truth`), plus "threshold", "flipped" (pseudo-labels that differ
// from the given label) and "refurbished" (clean samples whose label was changed: size, and how
// many of them are right now / were right before).
nlohmann::json pseudo_report(const std::vector<std::int64_t>& pseudo, const std::vector<std::int64_t>& given,
                             const std::vector<std::int64_t>& truth, const std::vector<std::int64_t>& clean,
                             double threshold);

// Scores the training split of cfg's dataset with the MoE checkpoint `moe` (its experts'
// modalities), writes <out_dir>/pseudo_labels.npy (int64, one per split position) and
// pseudo_report.json, and returns the report. cfg: dataset, labels, device, precision, test batch
// size and the data options.
nlohmann::json make_pseudo_labels(const TrainConfig& cfg, const std::filesystem::path& moe,
                                  const std::vector<std::int64_t>& clean, double threshold, bool refurbish,
                                  const std::filesystem::path& out_dir, const ProcessContext& proc);

}  // namespace ne::train
