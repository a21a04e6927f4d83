#pragma once
// Gradient averaging overlapped with backward, as PyTorch DDP's Reducer does it: the gradients of
// the parameters are packed into flat buckets in reverse parameter order (roughly the order in
// which backward produces them); a hook on every parameter adds its gradient into its bucket the
// moment backward has it, and a bucket whose every gradient is in starts its all-reduce at once,
// while backward goes on. Buckets start strictly in bucket order, so every process issues the same
// collectives in the same order whatever its timing.
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <mutex>
#include <vector>

namespace ne::dist {

// used[i]: loss.backward() gives params[i] a gradient here (its gradient accumulator is reachable
// from loss's graph), or params[i] has one already.
std::vector<bool> params_in_graph(const torch::Tensor& loss, const std::vector<torch::Tensor>& params);

class GradReducer {
 public:
  // starts summing `flat` (bucket `index`) in place over the processes; the result waits for it
  using Launch = std::function<std::function<void()>(int index, torch::Tensor& flat)>;

  // used[i]: params[i] has a gradient on at least one process (decided over all processes, so
  // every process builds the same buckets); an unused parameter's gradient is left alone.
  // A parameter listed twice is reduced once. Buckets hold at most `bucket_bytes` (one parameter
  // larger than that gets a bucket of its own) of one device and dtype; the first, at most
  // `first_bucket_bytes`, so that communication starts early (DDP's defaults: 25 MiB and 1 MiB).
  GradReducer(const std::vector<torch::Tensor>& params, const std::vector<bool>& used, std::int64_t bucket_bytes,
              std::int64_t first_bucket_bytes, double divisor, Launch launch);

  // loss.backward(); then every used gradient is (sum over the processes) / divisor, including
  // the gradient it had before (accumulation) and zeros where this process gave it none.
  // overlap false: every bucket starts after backward (for comparison).
  void backward(const torch::Tensor& loss, bool overlap = true);

  int buckets() const { return static_cast<int>(buckets_.size()); }
  // buckets of the last backward() that started while some gradient was still to come
  int launched_early() const { return launched_early_; }

 private:
  struct Bucket {
    torch::Tensor flat;
    std::vector<std::size_t> members;  // indices into params_
    std::vector<std::int64_t> offsets;
    int pending = 0;
    std::function<void()> wait;
  };
  void arrive(std::size_t param, const torch::Tensor& grad);
  void launch_ready(bool force);

  std::vector<torch::Tensor> params_;
  std::vector<int> bucket_of_;  // per parameter, -1: unused
  std::vector<std::int64_t> offset_of_;
  std::vector<Bucket> buckets_;
  double divisor_;
  Launch launch_;
  int next_ = 0, pending_total_ = 0, launched_early_ = 0;
  bool overlap_ = true;
  std::mutex mu_;
};

}  // namespace ne::dist
