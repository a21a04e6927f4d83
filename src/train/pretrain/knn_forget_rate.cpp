#include <torch/torch.h>

#include "train/pretrain/knn_forget_rate.h"

#include <algorithm>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "data/dataset.h"
#include "train/pretrain/encoder_eval.h"
#include "train/engine/loaders.h"

namespace ne::train {

double knn_tau(double estimate) { return std::clamp(estimate, 0.0, 0.95); }

bool wants_knn_forget_rate(const TrainConfig& cfg) {
  const auto kind = cfg.method.forget_rate.kind;
  if (kind == ForgetRate::Kind::knn) {
    NE_CHECK(!cfg.init_from.empty(), ConfigError,
             "method.forget_rate \"knn\" estimates the noise rate in a pretrained encoder's embedding: set "
             "train.init_from (--init-from) to the encoder (noiseerasar pretrain), or use \"confident\"");
    NE_CHECK(cfg.method.name == MethodKind::coteach, ConfigError,
             "method.forget_rate \"knn\": method {} has no forget rate (co-teaching has)", to_string(cfg.method.name));
    return true;
  }
  return kind == ForgetRate::Kind::estimate && !cfg.init_from.empty() && cfg.method.name == MethodKind::coteach;
}

namespace {

// A report of an earlier sitting of the same run that still fits cfg (same encoder, labels, k).
bool reusable(const nlohmann::json& old, const TrainConfig& cfg) {
  return old.is_object() && old.value("encoder", "") == cfg.init_from && old.value("labels", "") == cfg.labels &&
         old.value("k", -1) == cfg.method.knn_k && old.value("estimator", "") == cfg.method.knn_estimator &&
         old.contains("value");
}

}  // namespace

nlohmann::json resolve_knn_forget_rate(TrainConfig& cfg, bool resume, bool writer) {
  if (!wants_knn_forget_rate(cfg)) return nullptr;
  NE_CHECK(cfg.method.knn_k >= 1, ConfigError, "method.knn_k must be >= 1, got {}", cfg.method.knn_k);
  check_knn_estimator(cfg.method.knn_estimator, "method.knn_estimator");
  const auto file = std::filesystem::path(cfg.out) / cfg.name / "noise_rate_knn.json";
  nlohmann::json report;
  if (resume && std::filesystem::exists(file)) report = json::read_file(file);
  if (reusable(report, cfg)) {
    NE_LOG_INFO("[noise-rate] resumed: the kNN estimate {:.3f} of the first sitting ({})", report["value"].get<double>(),
                file.string());
  } else {
    const data::Dataset ds(cfg.dataset);
    const auto given = training_labels(ds, cfg.labels);
    TrainConfig ecfg = cfg;  // the encoder's view of the data (its modality must be the run's)
    models::Classifier net{nullptr};
    const auto features = encoder_features(cfg.init_from, ds, ecfg, false, net);
    NE_LOG_INFO("[noise-rate] embedding {} training samples with {} for the kNN estimate (labels never trained on)",
                given.size(), cfg.init_from);
    const auto a = encoder_knn_agreement(features, ds, ecfg, given, cfg.method.knn_k);
    report = knn_estimate_json(a, cfg.method.knn_estimator);
    report["k"] = cfg.method.knn_k;
    report["encoder"] = cfg.init_from;
    report["labels"] = cfg.labels;
    if (writer) {
      fs::ensure_dir(file.parent_path());
      json::write_file(file, report);
    }
  }
  const double tau = knn_tau(report.at("value").get<double>());
  cfg.method.forget_rate = ForgetRate{ForgetRate::Kind::given, tau};
  const auto other = other_knn_estimator(cfg.method.knn_estimator);
  NE_LOG_INFO("[noise-rate] kNN estimate {:.3f} ({}, 95% interval {:.3f}-{:.3f}; {} {:.3f}, reported only): tau = {:.3f}",
              report.at("value").get<double>(), cfg.method.knn_estimator, report.at("low").get<double>(),
              report.at("high").get<double>(), knn_estimator_label(other),
              report.at(other == "dawid-skene" ? "dawid_skene" : "cooccurrence").at("value").get<double>(), tau);
  return report;
}

}  // namespace ne::train
