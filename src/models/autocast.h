#pragma once
// Mixed precision of the forward passes (issue 30). The process has one forward precision, set
// once per run from the config (`precision`, --precision) after resolve_precision; every
// backbone's and the gate's forward opens an AutocastScope with it and returns fp32 (logits,
// embeddings, gate weights), so losses, softmax, the co-teaching ranking, SOP's u and v and the
// optimizer's (master) weights stay fp32, and checkpoints hold fp32 weights in either precision.
// Autocast state is thread-local, so a scope opened inside forward() holds on whatever thread
// runs it (the co-teaching pair's two threads).
#include <torch/torch.h>

#include "common/precision.h"

namespace ne::models {

// fp32 unless set. Not thread-local: one value for the whole process.
void set_forward_precision(Precision p);
Precision forward_precision();

// What `want` becomes on `device`: bf16 on a CPU without bf16 instructions (cpu_has_bf16) falls
// back to fp32 with one warning per process (oneDNN's emulated bf16 on plain AVX-512 is slower
// than fp32); fp16 on the CPU is a ConfigError (CUDA only).
Precision resolve_precision(Precision want, const torch::Device& device);
// resolve_precision, then set_forward_precision; returns the precision in force.
Precision apply_precision(Precision want, const torch::Device& device);

// RAII: autocast on `device_type` in `p` (fp32: nothing), as PyTorch's torch.autocast context
// does: the previous enabled flag and dtype restored, the nesting counted, and the cast-weight
// cache cleared when the outermost scope closes.
class AutocastScope {
 public:
  AutocastScope(Precision p, c10::DeviceType device_type);
  // the process's forward precision, on x's device
  explicit AutocastScope(const torch::Tensor& x) : AutocastScope(forward_precision(), x.device().type()) {}
  ~AutocastScope();
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;
  bool active() const { return active_; }

 private:
  bool active_ = false;
  bool cuda_ = false;
  bool prev_enabled_ = false;
  c10::ScalarType prev_dtype_ = c10::ScalarType::BFloat16;
};

// x in autocast's lower precision when autocast is on for x's device (CPU, CUDA) and x is fp32;
// otherwise x. For the activations an op of ours hands on in fp32 (the topology product), so that
// the convolutions after it do not each cast the same tensor again.
torch::Tensor to_autocast_dtype(const torch::Tensor& x);
// whether autocast is on for tensors of x's device (CPU, CUDA)
bool autocast_on(const torch::Tensor& x);

// x as fp32 (a no-op when it is already)
inline torch::Tensor to_fp32(const torch::Tensor& x) { return x.scalar_type() == torch::kFloat ? x : x.to(torch::kFloat); }

}  // namespace ne::models
