#include <torch/torch.h>

#include "models/autocast.h"

#include <ATen/autocast_mode.h>
#include <torch/version.h>

#include <atomic>
#include <mutex>

#include "common/error.h"
#include "common/log.h"

// LibTorch >= 2.4 names the autocast state by device type; 1.13 has one function pair per device.
#if defined(TORCH_VERSION_MAJOR) && (TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4))
#define NE_AUTOCAST_BY_DEVICE 1
#endif

namespace ne::models {

namespace {
std::atomic<Precision> g_precision{Precision::fp32};

bool autocast_enabled(bool cuda) {
#ifdef NE_AUTOCAST_BY_DEVICE
  return at::autocast::is_autocast_enabled(cuda ? at::kCUDA : at::kCPU);
#else
  return cuda ? at::autocast::is_enabled() : at::autocast::is_cpu_enabled();
#endif
}
c10::ScalarType autocast_dtype(bool cuda) {
#ifdef NE_AUTOCAST_BY_DEVICE
  return at::autocast::get_autocast_dtype(cuda ? at::kCUDA : at::kCPU);
#else
  return cuda ? at::autocast::get_autocast_gpu_dtype() : at::autocast::get_autocast_cpu_dtype();
#endif
}
void set_autocast(bool cuda, bool on, c10::ScalarType dtype) {
#ifdef NE_AUTOCAST_BY_DEVICE
  at::autocast::set_autocast_enabled(cuda ? at::kCUDA : at::kCPU, on);
  at::autocast::set_autocast_dtype(cuda ? at::kCUDA : at::kCPU, dtype);
#else
  if (cuda) {
    at::autocast::set_enabled(on);
    at::autocast::set_autocast_gpu_dtype(dtype);
  } else {
    at::autocast::set_cpu_enabled(on);
    at::autocast::set_autocast_cpu_dtype(dtype);
  }
#endif
}
}  // namespace

bool autocast_on(const torch::Tensor& x) {
  return (x.device().is_cpu() || x.device().is_cuda()) && autocast_enabled(x.device().is_cuda());
}

torch::Tensor to_autocast_dtype(const torch::Tensor& x) {
  if (x.scalar_type() != torch::kFloat || !autocast_on(x)) return x;
  return x.to(autocast_dtype(x.device().is_cuda()));
}

void set_forward_precision(Precision p) { g_precision.store(p); }
Precision forward_precision() { return g_precision.load(); }

Precision resolve_precision(Precision want, const torch::Device& device) {
  if (want == Precision::fp32 || device.is_cuda()) return want;
  NE_CHECK(want != Precision::fp16, ConfigError,
           "precision fp16 is for CUDA devices only; on the CPU use bf16 (or fp32)");
  if (cpu_has_bf16()) return want;
  static std::once_flag once;
  std::call_once(once, [] {
    NE_LOG_WARN("precision bf16: this CPU has no bf16 instructions (no avx512_bf16 or amx_bf16 in /proc/cpuinfo{}): "
                "running in fp32",
                std::getenv("NE_FORCE_NO_BF16") ? ", or NE_FORCE_NO_BF16 is set" : "");
  });
  return Precision::fp32;
}

Precision apply_precision(Precision want, const torch::Device& device) {
  const auto p = resolve_precision(want, device);
  set_forward_precision(p);
  return p;
}

AutocastScope::AutocastScope(Precision p, c10::DeviceType device_type) {
  if (p == Precision::fp32) return;
  cuda_ = device_type == c10::DeviceType::CUDA;
  NE_CHECK(cuda_ || device_type == c10::DeviceType::CPU, Error, "autocast: only CPU and CUDA tensors");
  NE_CHECK(cuda_ || p == Precision::bf16, ConfigError, "precision fp16 is for CUDA devices only");
  active_ = true;
  prev_enabled_ = autocast_enabled(cuda_);
  prev_dtype_ = autocast_dtype(cuda_);
  set_autocast(cuda_, true, p == Precision::bf16 ? at::kBFloat16 : at::kHalf);
  at::autocast::increment_nesting();
}

AutocastScope::~AutocastScope() {
  if (!active_) return;
  if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
  set_autocast(cuda_, prev_enabled_, prev_dtype_);
}

}  // namespace ne::models
