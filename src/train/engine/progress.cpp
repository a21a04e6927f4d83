#include "train/engine/progress.h"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

#include "common/log.h"

namespace ne::train {

Progress::Progress(std::string tag, std::int64_t total, std::int64_t plain_every)
    : tag_(std::move(tag)), total_(total), plain_every_(plain_every > 0 ? plain_every : std::max<std::int64_t>(1, total / 10)),
      tty_(::isatty(STDERR_FILENO) != 0 && log::level() != log::Level::quiet),
      start_(std::chrono::steady_clock::now()) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(std::int64_t done, std::int64_t samples, const std::string& extra) {
  const double t = elapsed_s();
  const double rate = t > 0 ? samples / t : 0.0;
  const double eta = done > 0 ? t * (total_ - done) / done : 0.0;
  if (tty_) {
    const int width = 24;
    const int filled = total_ ? static_cast<int>(width * done / total_) : width;
    std::string bar(filled, '#');
    bar += std::string(width - filled, '.');
    std::fprintf(stderr, "\r%s [%s] %lld/%lld  %.1f samples/s  ETA %.0fs  %s\033[K", tag_.c_str(), bar.c_str(),
                 static_cast<long long>(done), static_cast<long long>(total_), rate, eta, extra.c_str());
    std::fflush(stderr);
  } else if (done == total_ || done / plain_every_ != last_plain_) {
    last_plain_ = done / plain_every_;
    NE_LOG_INFO("{} {}/{} {:.1f} samples/s ETA {:.0f}s {}", tag_, done, total_, rate, eta, extra);
  }
}

void Progress::finish(const std::string& summary) {
  if (tty_) std::fprintf(stderr, "\r\033[K");
  NE_LOG_INFO("{} {}", tag_, summary);
}

}  // namespace ne::train
