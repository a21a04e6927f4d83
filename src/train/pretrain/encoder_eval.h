#pragma once
// Label-free quality readout of an encoder: embeddings of split rows and kNN top-1 on the test
// split against the training split's given labels (and its true labels, when the given labels
// are a noisy label file). Used by the pretrain run's per-epoch readout and by eval --knn.
#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/dataset.h"
#include "models/classifier.h"
#include "train/config.h"
#include "train/select/noise_rate.h"

namespace ne::train {

using FeatureFn = std::function<torch::Tensor(const torch::Tensor&)>;  // (N, C, T, V, M) -> (N, D)

// The embedding of `rows` of a split (empty: every row, in split order), un-augmented (the
// config's evaluation crop, window, feeder and modality), rows in the order given; no grad.
torch::Tensor split_embedding(const FeatureFn& features, const data::Dataset& ds, const std::string& split,
                              const TrainConfig& cfg, const std::vector<std::int64_t>& rows = {});

struct KnnReadout {
  int k = 0;
  double top1_given = 0;  // test truth predicted from the bank's given labels
  double top1_true = 0;   // the same from the bank's true labels
  bool noisy = false;     // the given labels are a noisy label file (else top1_true == top1_given)
  std::int64_t bank = 0, queries = 0;
  // {"knn_k", "knn_test_top1", "knn_test_top1_true_labels" (noisy only), "knn_bank", "knn_queries"}
  nlohmann::json to_json() const;
};

KnnReadout knn_readout(const torch::Tensor& bank, const std::vector<std::int64_t>& given,
                       const std::vector<std::int64_t>& truth, const torch::Tensor& queries,
                       const std::vector<std::int64_t>& query_truth, int k, int num_classes, bool noisy);

// The whole readout of an encoder for a config: bank = the training split's `train_rows` (empty:
// all) with `given` labels (per split row), queries = the test split.
KnnReadout encoder_knn_readout(const FeatureFn& features, const data::Dataset& ds, const TrainConfig& cfg,
                               const std::vector<std::int64_t>& train_rows, const std::vector<std::int64_t>& given, int k);

// A backbone file (encoder.pt or a classifier checkpoint) as a feature function for cfg's dataset:
// refused (ConfigError naming both sides) when its input channels, joints, persons or modality do
// not fit cfg's dataset and modality; cfg.modality becomes the file's when `take_modality` and the
// file records one. `net` receives the network (it must outlive the function).
FeatureFn encoder_features(const std::filesystem::path& encoder, const data::Dataset& ds, TrainConfig& cfg,
                           bool take_modality, models::Classifier& net);

// The kNN label agreement of every training-split row (rows in split order) for `given` labels
// (per split row) and the kNN noise-rate estimate of those labels (select/knn_agreement.h), in the
// encoder's embedding of the whole training split (un-augmented).
struct KnnAgreement {
  std::vector<float> agreement;
  NoiseRateEstimate noise_rate;    // Dawid-Skene on the neighbours' labels (select/knn_agreement.h)
  NoiseRateEstimate cooccurrence;  // the co-occurrence test (select/cooccurrence_rate.h)
  double deconvolution = 0;        // the deconvolution median rule (select/knn_agreement.h), for comparison
};
// The kNN noise-rate estimators a config can name (method.knn_estimator, pretrain.knn_estimator):
// "cooccurrence" (the default: select/cooccurrence_rate.h) or "dawid-skene" (select/knn_agreement.h).
// ConfigError naming `what` and the value otherwise.
void check_knn_estimator(const std::string& estimator, const std::string& what);
const NoiseRateEstimate& knn_estimate(const KnnAgreement& a, const std::string& estimator);
// The other of the two estimators' names (for "reported beside it" lines), and a name for text.
std::string other_knn_estimator(const std::string& estimator);
std::string knn_estimator_label(const std::string& estimator);  // "co-occurrence test" / "Dawid-Skene"
// {"value", "low", "high", "samples", "method", "estimator", "dawid_skene": {...}, "cooccurrence": {...},
// "deconvolution"}: the named estimate with both beside it.
nlohmann::json knn_estimate_json(const KnnAgreement& a, const std::string& estimator);
// The same from an embedding of the whole training split already computed (split_embedding).
KnnAgreement knn_agreement_of(const torch::Tensor& train_embedding, const data::Dataset& ds, const TrainConfig& cfg,
                              const std::vector<std::int64_t>& given, int k);
KnnAgreement encoder_knn_agreement(const FeatureFn& features, const data::Dataset& ds, const TrainConfig& cfg,
                                   const std::vector<std::int64_t>& given, int k);

}  // namespace ne::train
