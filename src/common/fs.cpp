#include "common/fs.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <random>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/error.h"

namespace ne::fs {

AtomicFile::AtomicFile(stdfs::path path) : path_(std::move(path)) {
  if (path_.has_parent_path()) ensure_dir(path_.parent_path());
  tmp_ = unique_temp_path(path_);
  f_ = std::fopen(tmp_.c_str(), "wb");
  NE_CHECK(f_ != nullptr, Error, "cannot create {}: {}", tmp_.string(), std::strerror(errno));
}

AtomicFile::~AtomicFile() {
  if (f_) {
    std::fclose(f_);
    std::error_code ec;
    stdfs::remove(tmp_, ec);
  }
}

void AtomicFile::write(const void* data, std::size_t bytes) {
  NE_CHECK(f_ != nullptr, Error, "write to {} after commit", path_.string());
  if (bytes == 0) return;
  std::size_t n = std::fwrite(data, 1, bytes, f_);
  NE_CHECK(n == bytes, Error, "writing {} failed: {}", path_.string(), std::strerror(errno));
}

void AtomicFile::seek(std::uint64_t offset) {
  NE_CHECK(std::fseek(f_, static_cast<long>(offset), SEEK_SET) == 0, Error, "seek in {} failed: {}",
           path_.string(), std::strerror(errno));
}

void AtomicFile::commit() {
  NE_CHECK(f_ != nullptr, Error, "{} committed twice", path_.string());
  bool ok = std::fflush(f_) == 0 && ::fsync(::fileno(f_)) == 0;
  int err = errno;
  ok = (std::fclose(f_) == 0) && ok;
  f_ = nullptr;
  if (!ok) {
    std::error_code ec;
    stdfs::remove(tmp_, ec);
    throw Error(fmt::format("writing {} failed: {}", path_.string(), std::strerror(err)));
  }
  std::error_code ec;
  stdfs::rename(tmp_, path_, ec);
  if (ec) {
    stdfs::remove(tmp_, ec);
    throw Error(fmt::format("cannot rename {} into place: {}", path_.string(), ec.message()));
  }
}

stdfs::path unique_temp_path(const stdfs::path& path) {
  static std::atomic<std::uint64_t> counter{0};
  std::random_device rd;
  auto tmp = path;
  tmp += fmt::format(".tmp-{}-{:08x}{:x}", ::getpid(), rd(), counter++);
  return tmp;
}

void write_atomic_with(const stdfs::path& path, const std::function<void(const stdfs::path& tmp)>& write) {
  if (path.has_parent_path()) ensure_dir(path.parent_path());
  const auto tmp = unique_temp_path(path);
  auto drop = [&] {
    std::error_code ec;
    stdfs::remove(tmp, ec);
  };
  try {
    write(tmp);
  } catch (...) {
    drop();
    throw;
  }
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  const bool synced = fd >= 0 && ::fsync(fd) == 0;
  const int err = errno;
  if (fd >= 0) ::close(fd);
  if (!synced) {
    drop();
    throw Error(fmt::format("writing {} failed: {}", path.string(), std::strerror(err)));
  }
  std::error_code ec;
  stdfs::rename(tmp, path, ec);
  if (ec) {
    drop();
    throw Error(fmt::format("cannot rename {} into place: {}", path.string(), ec.message()));
  }
}

void copy_atomic(const stdfs::path& src, const stdfs::path& dst) {
  write_atomic_with(dst, [&](const stdfs::path& tmp) {
    std::error_code ec;
    stdfs::copy_file(src, tmp, stdfs::copy_options::overwrite_existing, ec);
    NE_CHECK(!ec, Error, "cannot copy {} to {}: {}", src.string(), dst.string(), ec.message());
  });
}

void write_text_atomic(const stdfs::path& path, const std::string& text) {
  AtomicFile f(path);
  f.write(text);
  f.commit();
}

std::string read_text(const stdfs::path& path) {
  std::ifstream in(path, std::ios::binary);
  NE_CHECK(in.good(), DataError, "cannot open {}: {}", path.string(),
           stdfs::exists(path) ? "permission denied or not a file" : "no such file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void ensure_dir(const stdfs::path& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  stdfs::create_directories(dir, ec);
  NE_CHECK(!ec, Error, "cannot create directory {}: {}", dir.string(), ec.message());
}

}  // namespace ne::fs
