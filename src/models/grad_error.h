#pragma once
// How far a lower-precision training step's gradients are from fp32's (issue 30's bf16 accuracy
// question): on one model and one batch, the logits and the loss's gradients in `precision`
// (autocast, models/autocast.h; the loss in fp32) against the same step in fp32, as relative
// errors ||g_p - g_fp32|| / ||g_fp32||, over all parameters and per parameter group. Run on the
// official model's weights (`import-weights`) and batch beside PyTorch's own autocast
// (tools/grad_error_official.py), it says whether a bf16 accuracy cost is ours or bf16's.
#include <string>
#include <vector>

#include <torch/torch.h>

#include "common/precision.h"
#include "models/classifier.h"

namespace ne::models {

struct GradErrorGroup {
  std::string name;      // a parameter name with its layer index dropped ("l3.gcn1.PA" -> "gcn1.PA")
  int tensors = 0;       // the parameters in it
  double fp32_norm = 0;  // ||g_fp32|| over the group
  double rel_error = 0;  // ||g_p - g_fp32|| / ||g_fp32||
  bool zero = false;     // fp32_norm below 1e-6 of all parameters': zero in exact arithmetic, so rel_error is noise
};

struct GradErrorReport {
  Precision precision = Precision::bf16;  // in force (bf16 falls back to fp32 on a CPU without it)
  double logits_rel_error = 0, loss_fp32 = 0, loss_p = 0;
  double all_rel_error = 0;  // over every parameter but the excluded
  // tensors whose fp32 gradient is below 1e-6 of all parameters' (a conv bias before a BatchNorm:
  // zero in exact arithmetic), left out of all_rel_error; their groups keep them
  int excluded = 0;
  std::vector<GradErrorGroup> groups;  // sorted by name
};

// The group of parameter `key`: the key with its first component dropped when that is a layer
// ("l" and digits), and every numeric component ("convs.0") dropped.
std::string grad_group(const std::string& key);

// One training-mode forward and backward of `net` on (x, y) in fp32, then in `p`, from the same
// weights (BatchNorm in training mode normalises by the batch, so its running statistics do not
// enter). ConfigError when x and y disagree in batch size.
GradErrorReport grad_error(Classifier& net, const torch::Tensor& x, const torch::Tensor& y, Precision p);

}  // namespace ne::models
