#include <torch/torch.h>

#include "train/pretrain/encoder_eval.h"

#include "common/error.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "models/encoder_io.h"
#include "data/loader.h"
#include "train/engine/device.h"
#include "train/engine/loaders.h"
#include "train/engine/model_spec.h"
#include "train/select/knn.h"
#include "train/select/cooccurrence_rate.h"
#include "train/select/knn_agreement.h"

namespace ne::train {

torch::Tensor split_embedding(const FeatureFn& features, const data::Dataset& ds, const std::string& split,
                              const TrainConfig& cfg, const std::vector<std::int64_t>& rows) {
  auto opt = loader_options(cfg, false, {cfg.modality});
  opt.subset = rows;
  const auto& sp = ds.split(split);
  data::Loader loader(sp, ds.meta().layout, opt);
  auto e = embed(loader, [&](const data::Batch& b) { return features(b.x.at(0)); });
  // the evaluation loader keeps the given order (no shuffle, no dropped batch)
  const auto n = rows.empty() ? sp.size() : static_cast<std::int64_t>(rows.size());
  NE_CHECK(e.features.size(0) == n, Error, "split_embedding: {} rows embedded for {} asked", e.features.size(0), n);
  return e.features;
}

nlohmann::json KnnReadout::to_json() const {
  nlohmann::json j = {{"knn_k", k}, {"knn_test_top1", top1_given}, {"knn_bank", bank}, {"knn_queries", queries}};
  if (noisy) j["knn_test_top1_true_labels"] = top1_true;
  return j;
}

KnnReadout knn_readout(const torch::Tensor& bank, const std::vector<std::int64_t>& given,
                       const std::vector<std::int64_t>& truth, const torch::Tensor& queries,
                       const std::vector<std::int64_t>& query_truth, int k, int num_classes, bool noisy) {
  KnnReadout r;
  r.k = std::min<int>(k, static_cast<int>(bank.size(0)));
  r.noisy = noisy;
  r.bank = bank.size(0);
  r.queries = queries.size(0);
  NE_CHECK(given.size() == truth.size() && static_cast<std::int64_t>(given.size()) == bank.size(0), Error,
           "kNN readout: {} given and {} true labels for {} bank rows", given.size(), truth.size(), bank.size(0));
  const auto nn = cosine_knn(bank, queries, r.k, false);  // one search, two votes
  r.top1_given = top1(knn_vote(nn, given, num_classes), query_truth);
  r.top1_true = noisy ? top1(knn_vote(nn, truth, num_classes), query_truth) : r.top1_given;
  return r;
}

KnnReadout encoder_knn_readout(const FeatureFn& features, const data::Dataset& ds, const TrainConfig& cfg,
                               const std::vector<std::int64_t>& train_rows, const std::vector<std::int64_t>& given, int k) {
  const auto& train = ds.split("train");
  std::vector<std::int64_t> rows = train_rows;
  if (rows.empty())
    for (std::int64_t i = 0; i < train.size(); ++i) rows.push_back(i);
  NE_CHECK(static_cast<std::int64_t>(given.size()) == train.size(), Error, "kNN readout: {} given labels for {} training rows",
           given.size(), train.size());
  std::vector<std::int64_t> bank_given, bank_truth;
  for (auto i : rows) bank_given.push_back(given.at(i)), bank_truth.push_back(train.labels().at(i));
  const auto bank = split_embedding(features, ds, "train", cfg, rows);
  const auto queries = split_embedding(features, ds, "test", cfg);
  return knn_readout(bank, bank_given, bank_truth, queries, ds.split("test").labels(), k, ds.meta().num_classes,
                     !cfg.labels.empty());
}

FeatureFn encoder_features(const std::filesystem::path& encoder, const data::Dataset& ds, TrainConfig& cfg,
                           bool take_modality, models::Classifier& net) {
  const auto file = models::read_backbone_file(encoder);
  if (take_modality && !file.modality.empty()) cfg.modality = data::parse_modality(file.modality);
  auto want = model_spec(cfg, ds.meta(), ds.meta().channels);
  want.backbone = file.spec.backbone;  // any backbone and width: only the data must fit
  want.base_channels = file.spec.base_channels;
  want.hdgcn_com = file.spec.hdgcn_com;
  models::check_backbone_compatible(file, want, data::modality_name(cfg.modality), "encoder");
  const auto device = parse_device(cfg.device);
  net = models::backbone_from_file(file, device);
  auto held = net;
  return [held, device](const torch::Tensor& x) { return held->forward_features(x.to(device)); };
}

KnnAgreement encoder_knn_agreement(const FeatureFn& features, const data::Dataset& ds, const TrainConfig& cfg,
                                   const std::vector<std::int64_t>& given, int k) {
  return knn_agreement_of(split_embedding(features, ds, "train", cfg), ds, cfg, given, k);
}

KnnAgreement knn_agreement_of(const torch::Tensor& emb, const data::Dataset& ds, const TrainConfig& cfg,
                              const std::vector<std::int64_t>& given, int k) {
  // one kNN search: the agreement, both estimates from the same neighbour-label counts
  const auto counts = knn_label_counts(emb, given, k, ds.meta().num_classes);
  const auto own = torch::tensor(given, torch::kLong);
  const auto share = (counts.gather(1, own.unsqueeze(1)).squeeze(1) / static_cast<float>(k)).contiguous();
  KnnAgreement out;
  out.agreement.assign(share.data_ptr<float>(), share.data_ptr<float>() + share.numel());
  out.noise_rate = estimate_noise_rate_counts(counts, given, k, derive_seed(cfg.seed, seed_stream::kNoiseRate));
  out.deconvolution = deconvolution_noise_rate(counts, own);
  const auto flat = counts.contiguous();
  out.cooccurrence = estimate_noise_rate_cooccurrence({flat.data_ptr<float>(), flat.data_ptr<float>() + flat.numel()},
                                                      given, ds.meta().num_classes, k,
                                                      derive_seed(cfg.seed, seed_stream::kNoiseRate));
  return out;
}

void check_knn_estimator(const std::string& estimator, const std::string& what) {
  NE_CHECK(estimator == "cooccurrence" || estimator == "dawid-skene", ConfigError,
           "{} must be \"cooccurrence\" or \"dawid-skene\", got \"{}\"", what, estimator);
}

const NoiseRateEstimate& knn_estimate(const KnnAgreement& a, const std::string& estimator) {
  check_knn_estimator(estimator, "the kNN noise-rate estimator");
  return estimator == "dawid-skene" ? a.noise_rate : a.cooccurrence;
}

std::string other_knn_estimator(const std::string& estimator) {
  return estimator == "dawid-skene" ? "cooccurrence" : "dawid-skene";
}

std::string knn_estimator_label(const std::string& estimator) {
  return estimator == "dawid-skene" ? "Dawid-Skene" : "co-occurrence test";
}

nlohmann::json knn_estimate_json(const KnnAgreement& a, const std::string& estimator) {
  auto j = knn_estimate(a, estimator).to_json();
  j["estimator"] = estimator;
  j["dawid_skene"] = a.noise_rate.to_json();
  j["cooccurrence"] = a.cooccurrence.to_json();
  j["deconvolution"] = a.deconvolution;
  return j;
}

}  // namespace ne::train
