#pragma once
// The interface every backbone implements and the training engine relies on.
#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace ne::models {

struct ClassifierImpl : torch::nn::Module {
  // (N, C, T, V, M) -> logits (N, K)
  virtual torch::Tensor forward(torch::Tensor x) = 0;
  // (N, C, T, V, M) -> pooled embedding (N, F), before dropout and the final linear layer
  virtual torch::Tensor forward_features(torch::Tensor x) = 0;
  // dropout + fc: (N, F) -> (N, K)
  virtual torch::Tensor classify(torch::Tensor features) = 0;
  virtual int64_t feature_dim() const = 0;
  // Extra state-dict names that the official Python module emits for the same tensor:
  // (alias prefix, canonical prefix). HD-GCN's stray `conv_d` attribute is one.
  virtual std::vector<std::pair<std::string, std::string>> state_dict_aliases() const { return {}; }
};
using Classifier = std::shared_ptr<ClassifierImpl>;

}  // namespace ne::models
