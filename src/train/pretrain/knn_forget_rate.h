#pragma once
// method.forget_rate from the label-free embedding (issue 29 item 5) for `train`: "knn", or
// "auto" when train.init_from names a pretrained encoder, becomes the kNN noise-rate estimate of
// the run's labels (Dawid-Skene on the method.knn_k nearest neighbours' labels in the encoder's
// embedding of the whole training split; select/knn_agreement.h) before the first step, so
// co-teaching's tau comes from a space that never saw a label instead of networks that are still
// weak after the warm-up. "auto" without an encoder and "confident" keep the confident-learning
// estimate after the warm-up (select/noise_rate_observer.h). In `run` the pipeline's knn node does
// the same for every co-teaching stage (pretrain.forget_rate_from_knn).
#include <filesystem>

#include <nlohmann/json.hpp>

#include "train/config.h"

namespace ne::train {

// Co-teaching's tau from a kNN estimate: clamped to [0, 0.95], so a batch keeps at least 5%
// (train here and run's knn node alike).
double knn_tau(double estimate);

// Whether cfg asks for the kNN estimate (ConfigError: "knn" without train.init_from, or for a
// method without a forget rate).
bool wants_knn_forget_rate(const TrainConfig& cfg);

// Resolves it: cfg.method.forget_rate becomes the estimate (a given rate). Returns the report
// ({"value", "low", "high", "samples", "method", "k", "deconvolution", "encoder", "labels"}),
// written atomically to <out>/<name>/noise_rate_knn.json by the writer. With `resume` and that
// file present for the same encoder, labels and k, its value is reused (no recomputation, so a
// resumed run's config is the one it started with). Null (cfg unchanged) when not asked.
nlohmann::json resolve_knn_forget_rate(TrainConfig& cfg, bool resume, bool writer);

}  // namespace ne::train
