#pragma once
// One writer per run directory: <dir>/lock holds "<pid> <host>". A second process on the same
// directory refuses with a message naming the holder; a lock left by a process that no longer
// exists on this host is taken over with a warning. Removed when the holder finishes.
#include <filesystem>

namespace ne::train {

class RunLock {
 public:
  explicit RunLock(const std::filesystem::path& dir);  // throws ConfigError when the directory is in use
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  std::filesystem::path path_;
};

}  // namespace ne::train
