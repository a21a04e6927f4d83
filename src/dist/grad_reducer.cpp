#include <torch/torch.h>

#include "dist/grad_reducer.h"

#include <torch/csrc/autograd/function.h>

#include <mutex>
#include <unordered_map>
#include <unordered_set>

#include "common/error.h"

namespace ne::dist {

namespace {

// params[i]'s gradient accumulator is reachable from loss's graph
std::vector<bool> reachable(const torch::Tensor& loss, const std::vector<torch::Tensor>& params) {
  std::vector<bool> used(params.size(), false);
  std::unordered_map<const torch::autograd::Node*, std::vector<std::size_t>> accumulator_of;
  std::vector<std::shared_ptr<torch::autograd::Node>> keep;  // accumulators stay alive while we look
  for (std::size_t i = 0; i < params.size(); ++i) {
    if (!params[i].requires_grad()) continue;
    if (auto acc = torch::autograd::impl::try_get_grad_accumulator(params[i])) {
      accumulator_of[acc.get()].push_back(i);
      keep.push_back(std::move(acc));
    }
  }
  if (!loss.grad_fn()) return used;
  std::vector<torch::autograd::Node*> stack{loss.grad_fn().get()};
  std::unordered_set<torch::autograd::Node*> seen{stack.back()};
  while (!stack.empty()) {
    auto* node = stack.back();
    stack.pop_back();
    auto hit = accumulator_of.find(node);
    if (hit != accumulator_of.end())
      for (auto i : hit->second) used[i] = true;
    for (const auto& e : node->next_edges()) {
      auto* next = e.function.get();
      if (next && seen.insert(next).second) stack.push_back(next);
    }
  }
  return used;
}

}  // namespace

std::vector<bool> params_in_graph(const torch::Tensor& loss, const std::vector<torch::Tensor>& params) {
  auto used = reachable(loss, params);
  for (std::size_t i = 0; i < params.size(); ++i)
    if (params[i].grad().defined()) used[i] = true;
  return used;
}

GradReducer::GradReducer(const std::vector<torch::Tensor>& params, const std::vector<bool>& used,
                         std::int64_t bucket_bytes, std::int64_t first_bucket_bytes, double divisor, Launch launch)
    : divisor_(divisor), launch_(std::move(launch)) {
  NE_CHECK(used.size() == params.size(), Error, "GradReducer: {} used flags for {} parameters", used.size(), params.size());
  std::unordered_set<const void*> listed;
  for (std::size_t i = 0; i < params.size(); ++i)
    if (listed.insert(params[i].unsafeGetTensorImpl()).second) {
      params_.push_back(params[i]);
      bucket_of_.push_back(used[i] ? 0 : -1);
    }
  offset_of_.assign(params_.size(), 0);
  // reverse order: the last layers' gradients come first in backward
  std::int64_t bytes = 0;
  torch::Device dev = torch::kCPU;
  c10::ScalarType dtype = torch::kFloat;
  for (std::size_t k = params_.size(); k-- > 0;) {
    if (bucket_of_[k] < 0) continue;
    const auto& p = params_[k];
    const std::int64_t b = p.numel() * static_cast<std::int64_t>(p.element_size());
    const auto cap = buckets_.size() == 1 ? first_bucket_bytes : bucket_bytes;
    if (buckets_.empty() || p.device() != dev || p.scalar_type() != dtype || bytes + b > cap) {
      buckets_.emplace_back();
      dev = p.device();
      dtype = p.scalar_type();
      bytes = 0;
    }
    auto& bk = buckets_.back();
    offset_of_[k] = bk.offsets.empty() ? 0 : bk.offsets.back() + params_[bk.members.back()].numel();
    bk.members.push_back(k);
    bk.offsets.push_back(offset_of_[k]);
    bucket_of_[k] = static_cast<int>(buckets_.size()) - 1;
    bytes += b;
  }
}

void GradReducer::launch_ready(bool force) {
  while (next_ < buckets() && (force || buckets_[next_].pending == 0)) {
    auto& bk = buckets_[next_];
    if (pending_total_ > 0) ++launched_early_;
    bk.wait = launch_(next_, bk.flat);
    ++next_;
  }
}

void GradReducer::arrive(std::size_t param, const torch::Tensor& grad) {
  std::lock_guard<std::mutex> lock(mu_);  // a CUDA graph's hooks run on the device's autograd thread
  auto& bk = buckets_[bucket_of_[param]];
  if (grad.defined()) {
    torch::NoGradGuard ng;
    bk.flat.narrow(0, offset_of_[param], params_[param].numel()).add_(grad.reshape({-1}));
  }
  --bk.pending;
  --pending_total_;
  if (overlap_) launch_ready(false);
}

void GradReducer::backward(const torch::Tensor& loss, bool overlap) {
  overlap_ = overlap;
  const auto local = reachable(loss, params_);
  next_ = 0;
  pending_total_ = 0;
  launched_early_ = 0;
  std::vector<std::pair<std::size_t, unsigned>> hooks;
  {
    torch::NoGradGuard ng;
    for (auto& bk : buckets_) {
      std::int64_t n = 0;
      for (auto k : bk.members) n += params_[k].numel();
      const auto& first = params_[bk.members.front()];
      bk.flat = torch::zeros({n}, first.options().requires_grad(false));
      bk.pending = 0;
      bk.wait = nullptr;
      for (std::size_t m = 0; m < bk.members.size(); ++m) {
        const auto k = bk.members[m];
        const auto& p = params_[k];
        if (p.grad().defined()) bk.flat.narrow(0, bk.offsets[m], p.numel()).copy_(p.grad().reshape({-1}));
        if (local[k]) {
          ++bk.pending;
          ++pending_total_;
        }
      }
    }
  }
  for (auto& bk : buckets_)
    for (auto k : bk.members)
      if (local[k])
        hooks.emplace_back(k, params_[k].register_hook([this, k](const torch::Tensor& g) { arrive(k, g); }));
  if (overlap_) launch_ready(false);  // buckets that get no gradient here
  try {
    loss.backward();
  } catch (...) {
    for (auto& [k, h] : hooks) params_[k].remove_hook(h);
    throw;
  }
  for (auto& [k, h] : hooks) params_[k].remove_hook(h);
  // a gradient the graph reached but backward never delivered (an undefined incoming gradient)
  // stays zeros; the remaining buckets start now, still in order
  pending_total_ = 0;
  launch_ready(true);
  torch::NoGradGuard ng;
  for (auto& bk : buckets_) {
    if (bk.wait) bk.wait();
    bk.flat.div_(divisor_);
    for (std::size_t m = 0; m < bk.members.size(); ++m) {
      auto& p = params_[bk.members[m]];
      if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
      p.mutable_grad().copy_(bk.flat.narrow(0, bk.offsets[m], p.numel()).view_as(p));
    }
    bk.flat = torch::Tensor();
  }
}

}  // namespace ne::dist
