#include "train/engine/run_lock.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "common/error.h"
#include "common/log.h"

namespace ne::train {
namespace {

std::string host_name() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "unknown-host";
  return buf;
}

// Creates the lock file; false when it exists already.
bool try_create(const std::filesystem::path& p) {
  const int fd = ::open(p.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
  if (fd < 0) {
    NE_CHECK(errno == EEXIST, Error, "cannot create the lock {}: {}", p.string(), std::strerror(errno));
    return false;
  }
  const std::string text = std::to_string(::getpid()) + " " + host_name() + "\n";
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  NE_CHECK(ok, Error, "cannot write the lock {}", p.string());
  return true;
}

}  // namespace

RunLock::RunLock(const std::filesystem::path& dir) : path_(dir / "lock") {
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (try_create(path_)) return;
    long pid = 0;
    std::string host;
    {
      std::ifstream in(path_);
      in >> pid >> host;
    }
    const bool here = host == host_name();
    const bool alive = pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
    if (!here || alive || pid <= 0)
      throw ConfigError(fmt::format("run directory {} is in use by process {} on {} (lock file {}); wait for it to "
                                    "finish, or remove the lock file if that process is gone",
                                    dir.string(), pid, host.empty() ? "an unknown host" : host, path_.string()));
    NE_LOG_WARN("[train] {}: taking over a stale lock left by process {} (no longer running)", dir.string(), pid);
    std::error_code ec;
    std::filesystem::remove(path_, ec);
    NE_CHECK(!ec, Error, "run directory {}: cannot remove the stale lock {}: {} (is the run directory writable?)",
             dir.string(), path_.string(), ec.message());
  }
  throw Error(fmt::format("run directory {}: could not take the lock {}", dir.string(), path_.string()));
}

RunLock::~RunLock() {
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

}  // namespace ne::train
