#pragma once
// What the engine's step tests share: a tiny CTR-GCN spec and bit-exact weight comparisons.
#include <torch/torch.h>

#include <vector>

#include "models/factory.h"
#include "train/engine/method.h"

namespace ne::test {

// 4 classes, 3 channels, 1 person, width 8
inline models::ModelSpec tiny_spec() {
  models::ModelSpec s;
  s.in_channels = 3;
  s.num_classes = 4;
  s.persons = 1;
  s.base_channels = 8;
  return s;
}

// copies of every network's parameters, in order
inline std::vector<torch::Tensor> weights(train::Method& m) {
  std::vector<torch::Tensor> w;
  for (int k = 0; k < m.num_nets(); ++k)
    for (const auto& p : m.net_module(k).parameters()) w.push_back(p.detach().clone());
  return w;
}

inline bool bit_equal(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!torch::equal(a[i], b[i])) return false;
  return true;
}

}  // namespace ne::test
