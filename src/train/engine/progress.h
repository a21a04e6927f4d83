#pragma once
// Progress reporting for long loops: a redrawn bar with ETA on a TTY, plain periodic log lines
// otherwise (batch jobs, CI).
#include <chrono>
#include <cstdint>
#include <string>

namespace ne::train {

class Progress {
 public:
  Progress(std::string tag, std::int64_t total, std::int64_t plain_every = 0);
  // done: steps finished; samples: samples processed so far; extra: e.g. "loss 1.23 acc 0.45"
  void update(std::int64_t done, std::int64_t samples, const std::string& extra);
  void finish(const std::string& summary);
  double elapsed_s() const;

 private:
  std::string tag_;
  std::int64_t total_, plain_every_, last_plain_ = -1;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace ne::train
