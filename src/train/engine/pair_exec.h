#pragma once
// Runs two independent pieces of work (one per network of a pair) at once: the first on a
// persistent worker thread, the second on the caller, and returns when both are done. Used by
// co-teaching, whose two networks share nothing within a step but the batch and the small-loss
// exchange (their forwards run side by side, then their backwards), and by the CM-MoE with trained
// experts (the gate and joint expert beside the bone and motion experts).
//
// Every tensor operation of one network still runs on one thread in the same order, with the same
// intra-op thread count, so the numbers are bit-identical to running the two one after the other
// (tested); what changes is only that a 2-core machine trains a pair in about the time of one
// network. The worker inherits the caller's thread-local autograd state (grad mode and the like).
// Not for work that draws random numbers from a shared generator (e.g. dropout): the order of the
// draws would depend on timing.
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace ne::train {

class PairExecutor {
 public:
  explicit PairExecutor(bool parallel);
  ~PairExecutor();
  PairExecutor(const PairExecutor&) = delete;
  PairExecutor& operator=(const PairExecutor&) = delete;
  bool parallel() const { return parallel_; }
  // a() on the worker and b() on the caller, returning when both ended; an exception of either is
  // rethrown then (a's first). Without parallel: a(), then b().
  void run(const std::function<void()>& a, const std::function<void()>& b);

 private:
  void loop();
  bool parallel_;
  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::function<void()> task_;
  bool has_task_ = false, done_ = false, stop_ = false;
  std::exception_ptr error_;
};

}  // namespace ne::train
