#include <torch/torch.h>

#include "train/engine/device.h"

#include "common/error.h"
#include "dist/world.h"

namespace ne::train {

torch::Device parse_device(const std::string& s) {
  if (s == "cpu") return torch::kCPU;
  NE_CHECK(s.rfind("cuda", 0) == 0, ConfigError, "unknown device '{}' (valid: cpu, cuda, cuda:N)", s);
  NE_CHECK(torch::cuda::is_available(), ConfigError,
           "--device {}: CUDA is not available in this build or on this machine (LibTorch {}); use --device cpu", s,
           TORCH_VERSION);
  torch::Device d(s);
  // one process per GPU: a multi-process job's plain "cuda" is the GPU of LOCAL_RANK
  if (!d.has_index() && dist::active()) d = torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(dist::local_rank()));
  NE_CHECK(!d.has_index() || d.index() < static_cast<int>(torch::cuda::device_count()), ConfigError,
           "--device {}: only {} CUDA device(s)", s, torch::cuda::device_count());
  return d;
}

}  // namespace ne::train
