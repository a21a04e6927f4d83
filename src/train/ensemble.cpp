#include <torch/torch.h>

#include "train/ensemble.h"

#include "common/error.h"
#include "common/npy.h"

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
