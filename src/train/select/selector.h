#pragma once
// Global sample selection (NoiseEraSAR's GSS): each modality's expert scores EVERY training
// sample once (eval mode, no augmentation, the deterministic test-time crop), per-sample CE
// against the noisy label; per modality the lowest `keep` fraction is kept; the clean set is the
// union (the paper), or with min_votes > 1 the samples kept by at least that many modalities.
// Writes clean_indices.npy (int64, ascending split positions) and select_report.json.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/per_modality.h"
#include "train/config.h"
#include "train/engine/process_context.h"

namespace ne::train {

// What ranks the training samples of a modality for the selection: its expert's loss on the noisy
// label (the reference), the kNN label agreement in a pretrained embedding (higher = kept first;
// ties by the loss), or the mean of the two percentile ranks.
enum class SelectCriterion { loss, knn, loss_knn };
void to_json(nlohmann::json& j, SelectCriterion c);
void from_json(const nlohmann::json& j, SelectCriterion& c);
std::string to_string(SelectCriterion c);
// The per-sample ranking scores (smaller = cleaner) of one modality under criterion c; `agreement`
// is needed unless c is loss.
std::vector<float> selection_scores(const std::vector<float>& loss, const std::vector<float>* agreement, SelectCriterion c);

// One modality's inputs to the selection.
struct SelectExpert {
  std::filesystem::path checkpoint;     // the modality's expert
  std::filesystem::path knn_agreement;  // unless the criterion is loss: (N,) float32 .npy
};

struct SelectConfig {
  data::PerModality<SelectExpert> experts;  // one per modality, the selection's rows in modality order
  double keep = -1;                         // fraction per modality; < 0 = 1 - noise ratio
  // keep int(keep * N_c) of each noisy label c's N_c samples (per modality) instead of int(keep * N)
  // of all: the clean set's labels then follow the noisy labels' class counts, so experts that
  // favour a few classes cannot fill it with those classes' samples (default false: the reference)
  bool per_class = false;
  SelectCriterion criterion = SelectCriterion::loss;
  // the clean set: the samples kept by at least this many modalities (1: the union, the paper;
  // 2 of 3: a majority; the modality count: the intersection)
  int min_votes = 1;
  std::filesystem::path out_dir;
};

// Pure selection from losses: per row (modality) the int(keep * N) smallest (stable), union sorted.
// With `labels` (per_class): per row and label c the int(keep * N_c) smallest of that label's samples.
std::vector<std::int64_t> union_of_smallest(const std::vector<std::vector<float>>& losses, double keep,
                                            std::vector<std::vector<std::int64_t>>* per_modality = nullptr,
                                            const std::vector<std::int64_t>* labels = nullptr);

// The samples (ascending) that at least min_votes of the per-modality kept sets (each ascending)
// hold, of a split of n samples; min_votes 1 is their union.
std::vector<std::int64_t> kept_by_votes(const std::vector<std::vector<std::int64_t>>& per_modality, std::int64_t n,
                                        int min_votes);

// The share of wrong labels left in a clean set of `clean` of n samples when n * noise_rate of their
// labels are wrong and the samples left out are all wrong ones (at NW-UCLA 50% they are 96-98%):
// max(0, n * noise_rate - (n - clean)) / clean, 0 for an empty set. What the CM-MoE's small-loss
// fine-tuning forgets with moe.forget_residual (noise_rate: the rate the selection used, 1 - keep).
double residual_noise_rate(std::int64_t n, double noise_rate, std::int64_t clean);

// True when sc.out_dir holds a selection made by these experts (none newer than its clean set)
// with the same keep fraction, rule (per_class), criterion and min_votes (no agreement file newer): a pipeline re-run can reuse it. With `report`,
// a current selection's select_report.json is left there (read once).
bool selection_is_current(const SelectConfig& sc, nlohmann::json* report = nullptr);

// The Selector of the design card: runs the experts over the training split and writes the union
// clean index set. `cfg` supplies dataset, labels, device, batch size and the data options
// (window, test crop). In a multi-process job (proc) the processes share the scoring, every one
// selects from every sample's loss, and the writing process writes.
class Selector {
 public:
  Selector(TrainConfig cfg, SelectConfig sc, ProcessContext proc = ProcessContext::of_process())
      : cfg_(std::move(cfg)), sc_(std::move(sc)), proc_(std::move(proc)) {}
  // Writes clean_indices.npy and select_report.json into sc.out_dir; returns the report.
  nlohmann::json run();

 private:
  TrainConfig cfg_;
  SelectConfig sc_;
  ProcessContext proc_;
};

}  // namespace ne::train
