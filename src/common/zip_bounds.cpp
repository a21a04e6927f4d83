#include "common/zip_bounds.h"

#include <fmt/format.h>

namespace ne {

std::string zip_member_size_problem(bool stored, std::uint64_t comp_size, std::uint64_t size, std::uint64_t archive_bytes) {
  if (comp_size > archive_bytes)
    return fmt::format("member declares {} compressed bytes but the archive has only {} (corrupt zip)", comp_size,
                       archive_bytes);
  const std::uint64_t max_size = stored ? comp_size : comp_size * 1032 + 64;
  if (size > max_size)
    return fmt::format("member declares {} bytes from {} compressed bytes (impossible; corrupt zip)", size, comp_size);
  return {};
}

}  // namespace ne
