#pragma once
// The torch-free half of reading a torch.save() zip (models/torch_zip.h builds the tensors): the
// zip container and the pickled state dict, every declared size and index checked before use, so
// that a corrupt or hostile file is a CheckpointError naming it (fuzzed: tests/fuzz/fuzz_torch_zip).
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace ne::models::torchzip {

enum class DType { f32, f64, f16, bf16, i64, i32, i16, i8, u8, boolean };
int element_size(DType t);

// One tensor of the state dict: a strided view of a storage, checked to lie inside it.
struct TensorRef {
  std::string storage;  // key of Archive::storages
  DType dtype = DType::f32;
  std::int64_t offset = 0;  // in elements
  std::vector<std::int64_t> size, stride;
};

struct Archive {
  std::vector<std::pair<std::string, TensorRef>> entries;  // in file order
  std::map<std::string, std::string> storages;               // key -> raw little-endian bytes
};

inline constexpr int kMaxDims = 64;
inline constexpr std::size_t kMaxPickleObjects = std::size_t{1} << 24;

// Reads the archive at `path`: <prefix>/data.pkl and the storages it names (also a dict holding
// the state dict under "state_dict", "model", "model_state_dict" or "net").
Archive read_archive(const std::filesystem::path& path);

}  // namespace ne::models::torchzip
