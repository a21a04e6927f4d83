#pragma once
// File helpers. Every output is written to a temporary name beside the target and renamed into
// place only once complete, so a crash or a full disk never leaves a half-written file.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

namespace ne::fs {
namespace stdfs = std::filesystem;

// A file being written atomically: data goes to unique_temp_path(path), commit() flushes, fsyncs and
// renames it over <path>. Destroyed without commit(), the temporary is removed.
class AtomicFile {
 public:
  explicit AtomicFile(stdfs::path path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, std::size_t bytes);  // throws ne::Error naming the file (e.g. disk full)
  void write(const std::string& s) { write(s.data(), s.size()); }
  void seek(std::uint64_t offset);
  void commit();
  const stdfs::path& path() const { return path_; }
  const stdfs::path& temp_path() const { return tmp_; }

 private:
  stdfs::path path_, tmp_;
  std::FILE* f_ = nullptr;
};

// A temporary name beside `path` unique to this writer: "<path>.tmp-<pid>-<random>" (two
// processes writing the same file never share a temporary).
stdfs::path unique_temp_path(const stdfs::path& path);
// Atomic write through a writer that only takes a file name (LibTorch archives): `write` fills the
// temporary, which is then fsynced and renamed over `path`; on any failure the temporary is
// removed, the old `path` is untouched and the error names `path`.
void write_atomic_with(const stdfs::path& path, const std::function<void(const stdfs::path& tmp)>& write);
// Copies src over dst atomically.
void copy_atomic(const stdfs::path& src, const stdfs::path& dst);
void write_text_atomic(const stdfs::path& path, const std::string& text);
std::string read_text(const stdfs::path& path);  // throws DataError naming the file
void ensure_dir(const stdfs::path& dir);

}  // namespace ne::fs
