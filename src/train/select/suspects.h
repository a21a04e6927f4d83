#pragma once
// `noiseerasar suspects RUN_DIR`: the training samples whose given label is most likely wrong,
// for a user to fix. The experts of a pipeline run (coteach-{joint,bone,motion}/expert.pt; their
// mean class probabilities = the cross-modal agreement) or the expert of a single `train` run
// score every training sample un-augmented. Confident learning (Northcutt et al. 2021, cleanlab's
// find_label_issues with the confident joint): per class j the threshold t_j = mean predicted
// probability of j over the samples labelled j; a sample is flagged when some other class k has
// p_k >= t_k, and its proposed label is the most probable such class. Samples are ranked by
// self-confidence p_given (lowest first; cleanlab's default). Co-taught experts have dropped
// most mislabelled samples from their training, so their scores on those samples are close to
// out-of-sample predictions.
//
// Writes into RUN_DIR: suspects.csv (every training sample, most suspect first: index, name,
// given_label, proposed_label, confidence = 1 - p_given, p_proposed, flagged), suspects.json
// (counts; with known true labels: precision@k, recall, proposed-label accuracy),
// suspects_keyframes.json (the top-k sequences' keyframes for drawing) and suspects.html.
// --write-labels NAME: labels/NAME.npy in the dataset with the proposed label for flagged
// samples whose p_proposed >= the threshold, the given label elsewhere.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::train {

struct SuspectsOptions {
  std::filesystem::path run_dir;
  std::string device = "cpu";
  int batch_size = 64;
  int top_k = 24;                 // sequences drawn in suspects.html
  std::string write_labels;       // relabelled label file name (empty: none)
  double relabel_threshold = 0.5; // p_proposed needed to relabel
};

// Pure confident-learning ranking on probabilities (N x K row-major) and given labels.
struct SuspectRanking {
  std::vector<std::int64_t> order;     // rows, most suspect first
  std::vector<std::int64_t> proposed;  // per row: proposed label (= given when not flagged)
  std::vector<bool> flagged;           // per row
  std::vector<double> thresholds;      // per class t_j
};
SuspectRanking rank_suspects(const std::vector<float>& probs, const std::vector<std::int64_t>& given, int num_classes);

// Runs the whole command; returns suspects.json's content.
nlohmann::json find_suspects(const SuspectsOptions& o);

}  // namespace ne::train
