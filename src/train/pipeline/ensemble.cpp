#include <torch/torch.h>

#include "train/pipeline/ensemble.h"

#include "common/error.h"
#include "common/log.h"
#include "common/npy.h"
#include "train/engine/loaders.h"

namespace ne::train {

torch::Tensor load_scores(const std::filesystem::path& p, std::int64_t rows, std::int64_t cols) {
  std::vector<std::int64_t> shape;
  auto v = npy::load<float>(p, &shape);
  NE_CHECK(shape.size() == 2 && shape[0] == rows && shape[1] == cols, DataError,
           "{}: scores of shape ({}) but the test split needs ({}, {})", p.string(),
           shape.size() == 2 ? std::to_string(shape[0]) + ", " + std::to_string(shape[1]) : "?", rows, cols);
  for (float x : v) NE_CHECK(std::isfinite(x), DataError, "{}: non-finite score", p.string());
  return torch::from_blob(v.data(), {rows, cols}, torch::kFloat).clone();
}

torch::Tensor ensemble_scores(const std::vector<torch::Tensor>& scores, const std::vector<double>& weights) {
  NE_CHECK(!scores.empty() && scores.size() == weights.size(), ConfigError, "{} score files for {} weights",
           scores.size(), weights.size());
  auto out = torch::zeros_like(scores[0]);
  for (std::size_t i = 0; i < scores.size(); ++i) out += weights[i] * scores[i].softmax(1);
  return out;
}

}  // namespace ne::train

namespace ne::train {

std::vector<double> choose_ensemble_weights(const std::vector<torch::Tensor>& scores, const torch::Tensor& labels,
                                            const std::vector<double>& prior, int steps, double* acc) {
  NE_CHECK(!scores.empty() && scores.size() == prior.size() && steps >= 1, ConfigError,
           "choose_ensemble_weights: {} score sets for {} prior weights", scores.size(), prior.size());
  const std::size_t S = scores.size();
  double psum = 0;
  for (double w : prior) psum += w;
  std::vector<torch::Tensor> probs;
  for (auto& s : scores) probs.push_back(s.to(torch::kDouble).softmax(1));
  std::vector<int> c(S, 0);
  std::vector<double> best;
  double best_acc = -1;
  // every composition of `steps` into S non-negative parts
  std::function<void(std::size_t, int)> rec = [&](std::size_t i, int left) {
    if (i + 1 == S) {
      c[i] = left;
      std::vector<double> w(S);
      auto fused = torch::zeros_like(probs[0]);
      for (std::size_t k = 0; k < S; ++k) {
        w[k] = double(c[k]) / steps;
        if (c[k]) fused += w[k] * probs[k];
      }
      const double a = fused.argmax(1).eq(labels).to(torch::kDouble).mean().item<double>();
      if (a > best_acc + 1e-12) best_acc = a, best = w;
      return;
    }
    for (int v = 0; v <= left; ++v) c[i] = v, rec(i + 1, left - v);
  };
  {  // the prior itself is the first candidate: a grid point must be strictly better to replace it
    auto fused = torch::zeros_like(probs[0]);
    for (std::size_t k = 0; k < S; ++k) fused += (prior[k] / psum) * probs[k];
    best_acc = fused.argmax(1).eq(labels).to(torch::kDouble).mean().item<double>();
    best = prior;
  }
  rec(0, steps);
  if (acc) *acc = best_acc;
  return best;
}

// Ensemble weights chosen on the noisy validation split: every co-teaching stage wrote its
// expert's validation logits (val_scores.npy, rows = val_index.npy).
std::vector<double> choose_stream_weights(const std::filesystem::path& root, const std::vector<std::string>& modalities,
                                          const data::Dataset& ds, const std::string& labels,
                                          const std::vector<double>& prior, nlohmann::json& report) {
  std::vector<torch::Tensor> val;
  std::vector<std::int64_t> index;
  for (const auto& m : modalities) {
    const auto dir = root / ("coteach-" + m);
    NE_CHECK(std::filesystem::exists(dir / "val_scores.npy"), ConfigError,
             "ensemble.choose = val needs {}/val_scores.npy (a validation split: train.val_fraction > 0)", dir.string());
    auto idx = npy::load<std::int64_t>(dir / "val_index.npy");
    NE_CHECK(index.empty() || idx == index, DataError, "{}: validation rows differ from the other streams'", dir.string());
    index = idx;
    val.push_back(load_scores(dir / "val_scores.npy", static_cast<std::int64_t>(idx.size()), ds.meta().num_classes));
  }
  const auto noisy = training_labels(ds, labels);
  std::vector<std::int64_t> y;
  for (auto i : index) y.push_back(noisy.at(i));
  double acc = 0;
  auto w = choose_ensemble_weights(val, torch::tensor(y, torch::kLong), prior, 10, &acc);
  report["val_samples"] = index.size();
  report["val_acc_noisy"] = acc;
  report["chosen"] = w;
  NE_LOG_INFO("[run] ensemble weights chosen on the noisy validation split ({} samples): {} (val acc {:.3f})",
              index.size(), nlohmann::json(w).dump(), acc);
  return w;
}

}  // namespace ne::train
