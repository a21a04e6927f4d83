#pragma once
// The compute device of a run.
#include <torch/torch.h>

#include <string>

namespace ne::train {

// "cpu", "cuda" or "cuda:N"; throws ConfigError when CUDA is absent or N is out of range.
torch::Device parse_device(const std::string& s);

}  // namespace ne::train
