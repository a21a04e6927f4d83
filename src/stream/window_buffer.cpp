#include "stream/window_buffer.h"

#include <algorithm>

#include "common/error.h"

namespace ne::stream {

void WindowPlan::validate() const {
  NE_CHECK(window >= 1 && window <= 100000, ConfigError, "--window must be in 1..100000, got {}", window);
  NE_CHECK(hop >= 1, ConfigError, "--hop must be >= 1, got {}", hop);
  NE_CHECK(min_frames >= 0 && min_frames <= window, ConfigError, "--min-frames must be in 0..--window ({}), got {}",
           window, min_frames);
}

WindowBuffer::WindowBuffer(WindowPlan plan, std::size_t frame_floats)
    : plan_(plan), floats_(frame_floats), ring_(frame_floats * plan.window), numbers_(plan.window, -1) {
  plan_.validate();
  NE_CHECK(frame_floats >= 1, ConfigError, "a stream frame needs at least one number");
}

bool WindowBuffer::push(const std::vector<float>& frame, std::int64_t number) {
  NE_CHECK(frame.size() == floats_, Error, "stream window: a frame of {} numbers, expected {}", frame.size(), floats_);
  const int slot = (head_ + size_) % plan_.window;
  std::copy(frame.begin(), frame.end(), ring_.begin() + static_cast<std::ptrdiff_t>(slot * floats_));
  numbers_[slot] = number;
  if (size_ < plan_.window)
    ++size_;
  else
    head_ = (head_ + 1) % plan_.window;
  ++pushed_;
  const std::int64_t first = plan_.first_due();
  if (pushed_ < first || (pushed_ - first) % plan_.hop != 0) return false;
  last_due_ = pushed_;
  return true;
}

bool WindowBuffer::flush() {
  if (pushed_ == 0 || last_due_ == pushed_) return false;
  last_due_ = pushed_;
  return true;
}

const float* WindowBuffer::frame_at(int k) const {
  return ring_.data() + static_cast<std::size_t>((head_ + k) % plan_.window) * floats_;
}

std::int64_t WindowBuffer::first_number() const { return size_ ? numbers_[head_] : -1; }

std::int64_t WindowBuffer::last_number() const { return size_ ? numbers_[(head_ + size_ - 1) % plan_.window] : -1; }

void WindowBuffer::copy_ctvm(float* dst, int C, int V, int M) const {
  NE_CHECK(static_cast<std::size_t>(C) * V * M == floats_, Error, "stream window: C {} x V {} x M {} != {} numbers", C, V, M,
           floats_);
  const int T = plan_.window;
  std::fill(dst, dst + static_cast<std::size_t>(C) * T * V * M, 0.f);
  for (int t = 0; t < size_; ++t) {
    const float* f = frame_at(t);  // (M, V, C)
    for (int m = 0; m < M; ++m)
      for (int v = 0; v < V; ++v)
        for (int c = 0; c < C; ++c)
          dst[((static_cast<std::size_t>(c) * T + t) * V + v) * M + m] = f[(static_cast<std::size_t>(m) * V + v) * C + c];
  }
}

}  // namespace ne::stream
