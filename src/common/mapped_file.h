#pragma once
// A whole file mapped read-only into memory (the page cache, not the heap): readers parse it in
// place, so a multi-gigabyte annotation file is never copied whole into RAM.
#include <cstddef>
#include <filesystem>
#include <string_view>

namespace ne {

class MappedFile {
 public:
  // DataError naming the file when it cannot be opened or mapped; an empty file maps to an empty view.
  explicit MappedFile(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::string_view view() const { return {static_cast<const char*>(base_), size_}; }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  void* base_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace ne
