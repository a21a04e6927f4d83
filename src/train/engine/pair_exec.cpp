#include <ATen/Parallel.h>
#include <ATen/ThreadLocalState.h>

#include "train/engine/pair_exec.h"

namespace ne::train {

namespace {
// Runs fn, returning what it threw (null when it returned).
std::exception_ptr capture(const std::function<void()>& fn) {
  try {
    fn();
  } catch (...) {
    return std::current_exception();
  }
  return nullptr;
}
}  // namespace

PairExecutor::PairExecutor(bool parallel) : parallel_(parallel) {
  if (parallel_) worker_ = std::thread([this] { loop(); });
}

PairExecutor::~PairExecutor() {
  if (!parallel_) return;
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  worker_.join();
}

void PairExecutor::loop() {
  at::init_num_threads();  // this thread's OpenMP team size = the process's intra-op thread count
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    cv_.wait(lk, [this] { return has_task_ || stop_; });
    if (stop_) return;
    auto task = std::move(task_);
    has_task_ = false;
    lk.unlock();
    const auto err = capture(task);
    lk.lock();
    error_ = err;
    done_ = true;
    cv_.notify_all();
  }
}

void PairExecutor::run(const std::function<void()>& a, const std::function<void()>& b) {
  if (!parallel_) {
    a();
    b();
    return;
  }
  at::ThreadLocalState state;  // the caller's grad mode etc., applied on the worker for a()
  {
    std::lock_guard<std::mutex> lk(mu_);
    task_ = [&a, state] {
      at::ThreadLocalStateGuard guard(state);
      a();
    };
    has_task_ = true;
    done_ = false;
    error_ = nullptr;
  }
  cv_.notify_all();
  const auto eb = capture(b);
  std::exception_ptr ea;
  {
    std::unique_lock<std::mutex> lk(mu_);
    cv_.wait(lk, [this] { return done_; });
    ea = error_;
  }
  if (ea) std::rethrow_exception(ea);
  if (eb) std::rethrow_exception(eb);
}

}  // namespace ne::train
