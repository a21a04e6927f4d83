#pragma once
// The loop of `noiseerasar stream` (torch-free): frames from a line stream into the window, one
// JSON line per due window on `out`, bad lines reported on `err` with their line number and
// skipped, the last window flushed at the end. The model is a callback, so the loop is tested
// without one (tests/stream).
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "stream/frame_parser.h"
#include "stream/window_buffer.h"

namespace ne::stream {

// The model's output on one window: the scores (K logits, what `eval` writes to scores.npy; a
// CM-MoE's fused logits) and their softmax.
struct WindowScores {
  std::vector<float> logits, probs;
};
// One window given as (C, window, V, M) floats of which the first `valid` frames are the
// stream's (the rest zero).
using WindowModel = std::function<WindowScores(const float* ctvm, int window, int valid)>;

struct SessionOptions {
  FrameShape shape;
  WindowPlan plan;
  std::vector<std::string> class_names;  // may be empty: "name" is then null
  int top_k = 5;
  bool scores = false;     // add "scores": the K logits
  int max_reported = 100;  // bad lines reported one by one; then only counted
};

struct SessionStats {
  std::int64_t lines = 0, frames = 0, bad = 0, windows = 0;
};

SessionStats run_session(std::istream& in, std::ostream& out, std::ostream& err, const SessionOptions& o,
                         const WindowModel& model);

// The output line of one window (without latency_ms): frame (the newest frame's number), frames
// (frames in the window), label, name, confidence, top5 ([[label, probability], ...], best first).
nlohmann::json window_json(const std::vector<float>& probs, std::int64_t frame, int frames,
                           const std::vector<std::string>& class_names, int top_k);

}  // namespace ne::stream
