#pragma once
// The sliding window of `noiseerasar stream` (torch-free): the last `window` frames, and when a
// prediction is due. With n frames pushed so far, one is due at n = min_frames, min_frames + hop,
// min_frames + 2 hop, ...; at the end of the stream flush() makes one more due when frames came
// after the last one (or none was due yet: a stream shorter than min_frames gets one prediction,
// on all its frames).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace ne::stream {

struct WindowPlan {
  int window = 64;     // frames kept (the oldest dropped first)
  int hop = 8;         // frames between two predictions
  int min_frames = 0;  // frames before the first prediction; 0 = window
  int first_due() const { return min_frames > 0 ? min_frames : window; }
  void validate() const;  // ConfigError naming the option
};

class WindowBuffer {
 public:
  WindowBuffer(WindowPlan plan, std::size_t frame_floats);
  // Appends one frame (frame_floats floats, any layout) with its number; true when a prediction is due.
  bool push(const std::vector<float>& frame, std::int64_t number);
  bool flush();  // end of stream: true when a last prediction is due (then the window is as it stands)
  int size() const { return size_; }           // frames in the window, <= plan.window
  std::int64_t pushed() const { return pushed_; }
  std::int64_t first_number() const;            // the number of the window's oldest frame
  std::int64_t last_number() const;             // and of its newest
  // The window as (C, window, V, M) floats, oldest frame first, frames size().. zero, from frames
  // stored as (M, V, C): what a dataset sample with size() valid frames looks like.
  void copy_ctvm(float* dst, int C, int V, int M) const;
  const WindowPlan& plan() const { return plan_; }

 private:
  const float* frame_at(int k) const;  // k-th oldest frame of the window
  WindowPlan plan_;
  std::size_t floats_;
  std::vector<float> ring_;
  std::vector<std::int64_t> numbers_;
  int head_ = 0, size_ = 0;  // head_: slot of the oldest frame
  std::int64_t pushed_ = 0, last_due_ = 0;
};

}  // namespace ne::stream
